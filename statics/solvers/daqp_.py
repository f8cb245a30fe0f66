"""DAQP (dual active-set) QPs and LPs for small dense problems, set up once and re-solved.

The same problem form and interface as :class:`statics.solvers.PiqpProblem`:

    min  x^T P x / 2 + c^T x   s.t.   A x = b,   G x <= h,   x_l <= x <= x_u.

DAQP (Arnström, Bemporad and Axehill 2022, "A dual active-set solver for
embedded quadratic programming using recursive LDL^T updates", IEEE TAC) keeps
its workspace in a ``daqp.Model``; ``update`` changes the right-hand sides and
``solve`` (or ``resolve``, both at once) starts again from the previous active
set. ``P = 0`` (an LP) is solved with DAQP's proximal-point iterations. DAQP is
optional (the ``fast`` extra): it is imported when a problem is built, and its
absence raises :class:`statics.exceptions.MissingDependencyError`.
"""

from __future__ import annotations

import importlib
import time
from types import ModuleType
from typing import Any

import numpy as np

from statics.exceptions import MissingDependencyError, SolverError
from statics.solvers.program import DEFAULT_EPS, QuadraticProgram
from statics.solvers.result import Primal, Solution, SolverStatus
from statics.validation import freeze

#: DAQP's exit flags (its documentation, "exitflag").
_STATUS = {
    1: SolverStatus.OPTIMAL,
    -1: SolverStatus.INFEASIBLE,
    -3: SolverStatus.UNBOUNDED,
    -4: SolverStatus.MAX_ITER,
}
_MESSAGES = {
    2: "soft optimal",
    1: "optimal",
    -1: "infeasible",
    -2: "cycling",
    -3: "unbounded",
    -4: "iteration limit",
    -5: "nonconvex",
    -6: "overdetermined initial active set",
}
#: DAQP's constraint sense flags.
_INEQUALITY, _EQUALITY = 0, 5
#: The extra of the distribution that installs DAQP.
DAQP_EXTRA = "fast"


def require_daqp() -> ModuleType:
    """The ``daqp`` module; :class:`MissingDependencyError` if it is not installed."""
    try:
        return importlib.import_module("daqp")
    except ImportError as error:
        raise MissingDependencyError("daqp", DAQP_EXTRA) from error


class DaqpProblem:
    """One QP (or LP, ``P = 0``) in a DAQP workspace; :meth:`update` then :meth:`solve`
    (or :meth:`resolve`).

    Args:
        program: the problem's data (copied into DAQP's workspace; dense only).
        eps: DAQP's primal feasibility tolerance.
        max_iter: its iteration limit.
        name: what the problem computes, in messages.

    Raises:
        MissingDependencyError: ``daqp`` is not installed (extra ``fast``).
        SolverError: DAQP refuses the problem at setup.
    """

    solver = "daqp"
    sparse = False

    def __init__(
        self,
        program: QuadraticProgram,
        *,
        eps: float = DEFAULT_EPS,
        max_iter: int = 1000,
        name: str = "qp",
    ) -> None:
        daqp = require_daqp()
        self.name = name
        n = program.dim
        rows = [np.zeros((0, n)) if M is None else M for M in (program.A, program.G)]
        self._p, self._q = rows[0].shape[0], rows[1].shape[0]
        b = np.zeros(0) if program.b is None else program.b
        h = np.zeros(0) if program.h is None else program.h
        x_lower = np.full(n, -np.inf) if program.x_lower is None else program.x_lower
        x_upper = np.full(n, np.inf) if program.x_upper is None else program.x_upper
        # Rows: the n simple bounds first (DAQP's convention), then A, then G.
        self._upper = np.r_[x_upper, b, h]
        self._lower = np.r_[x_lower, b, np.full(self._q, -np.inf)]
        sense = np.full(n + self._p + self._q, _INEQUALITY, dtype=np.int32)
        sense[n : n + self._p] = _EQUALITY
        self._n = n
        self._update_flag = 0
        self._lam = np.zeros(n + self._p + self._q)  # the multipliers of the last solve
        self._model = daqp.Model()
        self._model.settings = {"primal_tol": eps, "iter_limit": max_iter}
        flag, _ = self._model.setup(
            np.array(program.P),
            np.array(program.c),
            np.vstack(rows),
            self._upper,
            self._lower,
            sense,
        )
        if flag < 0:
            message = _MESSAGES.get(flag, f"exit flag {flag}")
            raise SolverError(f"{self.solver}, {name}", flag, f"setup failed ({message})")

    def update(
        self,
        *,
        c: np.ndarray | None = None,
        b: np.ndarray | None = None,
        h: np.ndarray | None = None,
        x_lower: np.ndarray | None = None,
        x_upper: np.ndarray | None = None,
    ) -> None:
        """New right-hand sides, bounds or linear cost; the matrices stay as set up. DAQP's
        update may find the equalities inconsistent (flag -1): the next solve says so."""
        n, p = self._n, self._p
        if x_lower is not None:
            self._lower[:n] = x_lower
        if x_upper is not None:
            self._upper[:n] = x_upper
        if b is not None:
            self._upper[n : n + p] = b
            self._lower[n : n + p] = b
        if h is not None:
            self._upper[n + p :] = h
        if b is None and h is None and x_lower is None and x_upper is None:
            self._update_flag = self._model.update(f=c)
        else:
            self._update_flag = self._model.update(f=c, bupper=self._upper, blower=self._lower)

    def solve(self) -> Solution:
        """Solve from the current data, starting from the previous active set."""
        start = time.perf_counter()
        flag, x, info = self._solve()
        solve_time = time.perf_counter() - start
        y, z = self.duals()
        return Solution(
            status=_STATUS.get(flag, SolverStatus.NUMERICAL_ERROR),
            x=x,
            y=y,
            z=z,
            iterations=int(info["iterations"]),
            solve_time=solve_time,
            solver=self.solver,
            raw_status=int(flag),
            message=_MESSAGES.get(flag, f"exit flag {flag}"),
        )

    def resolve(
        self,
        *,
        c: np.ndarray | None = None,
        b: np.ndarray | None = None,
        h: np.ndarray | None = None,
        x_lower: np.ndarray | None = None,
        x_upper: np.ndarray | None = None,
    ) -> Primal:
        """:meth:`update`, then solve: the status, ``x`` and the iterations (:meth:`duals`
        reads the duals of this solve until the next)."""
        self.update(c=c, b=b, h=h, x_lower=x_lower, x_upper=x_upper)
        flag, x, info = self._solve()
        return _STATUS.get(flag, SolverStatus.NUMERICAL_ERROR), x, int(info["iterations"])

    def duals(self) -> tuple[np.ndarray, np.ndarray]:
        """The last solve's duals (read-only): of the equalities, of the inequalities."""
        n, p = self._n, self._p
        return self._lam[n : n + p], self._lam[n + p :]

    def _solve(self) -> tuple[int, np.ndarray, dict[str, Any]]:
        """DAQP's solve: its exit flag, ``x`` (read-only) and its info; keeps the multipliers."""
        x, _, flag, info = self._model.solve()
        if self._update_flag < 0:
            # DAQP's update already found the new data inconsistent (it then solves the old
            # problem): its flag, not the solve's, is the answer.
            flag = self._update_flag
        self._lam = info["lam"]
        freeze(x, self._lam)  # fresh arrays on every solve: no copies
        return flag, x, info
