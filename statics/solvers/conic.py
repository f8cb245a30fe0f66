"""Second-order-cone programs with Clarabel: the exact friction cones.

    min  x^T P x / 2 + c^T x   s.t.   A x = b,   G x <= h,   M_i x + m_i in Q^{k_i},

``Q^k = {u : u_0 >= ||(u_1, ..., u_{k-1})||}``. :class:`ConicProgram` holds the data;
:class:`ClarabelProblem` sets it up once in Clarabel (an interior-point solver for
conic programs, Goulart and Chen 2024) and re-solves it after :meth:`update` of the
right-hand sides (Clarabel's data update: its symbolic factorisation is kept).

A solve is accepted as ``OPTIMAL`` only with Clarabel's own certificate below the
tolerances: primal and dual residuals at most :data:`CONIC_TOLERANCE` and a duality
gap at most :data:`CONIC_TOLERANCE` (absolute, or relative to the objective), else
it is a solver failure (:mod:`statics.solvers.result`).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp

from statics.exceptions import MissingDependencyError, ShapeError
from statics.solvers.result import Solution, SolverStatus
from statics.validation import freeze

#: Clarabel's feasibility and gap tolerances, and the certificate's bound on them.
CONIC_TOLERANCE = 1e-9
#: Clarabel's iteration limit.
CONIC_MAX_ITER = 200


def _clarabel() -> Any:
    try:
        import clarabel
    except ImportError as error:  # pragma: no cover - clarabel is a core dependency
        raise MissingDependencyError("clarabel", "exact") from error
    return clarabel


@dataclass(frozen=True, eq=False)
class ConicProgram:
    """The data of a second-order-cone program (module docstring).

    Attributes:
        P: (n, n) positive semi-definite cost; c: (n,).
        A, b: equalities (p, n), (p,); G, h: inequalities (q, n), (q,) (0 rows: none).
        cones: the second-order cones, each ``(M_i, m_i)`` (k_i, n), (k_i,).
    """

    P: np.ndarray
    c: np.ndarray
    A: np.ndarray
    b: np.ndarray
    G: np.ndarray
    h: np.ndarray
    cones: tuple[tuple[np.ndarray, np.ndarray], ...] = field(default=())

    def __post_init__(self) -> None:
        n = len(self.c)
        for name, matrix, rhs in (("A", self.A, self.b), ("G", self.G, self.h)):
            if matrix.shape != (len(rhs), n):
                raise ShapeError(name, matrix.shape, f"({len(rhs)}, {n})")
        for i, (M, m) in enumerate(self.cones):
            if M.shape != (len(m), n) or len(m) < 2:
                raise ShapeError(f"cones[{i}]", M.shape, f"(k >= 2, {n})")

    @property
    def offsets(self) -> np.ndarray:
        """The right-hand side of Clarabel's ``A x + s = b``: ``[b; h; m_1; ...]``."""
        return np.concatenate([self.b, self.h, *(m for _, m in self.cones)])


class ClarabelProblem:
    """One :class:`ConicProgram` in Clarabel, set up once; :meth:`update`, then :meth:`solve`.

    Raises:
        MissingDependencyError: Clarabel is not installed.
    """

    def __init__(self, program: ConicProgram, *, name: str = "conic") -> None:
        clarabel = _clarabel()
        self.name, self.solver = name, "clarabel"
        self._program = program
        self._p, self._q = len(program.b), len(program.h)
        rows = [program.A, program.G, *(-M for M, _ in program.cones)]
        cones: list[object] = []
        if self._p:
            cones.append(clarabel.ZeroConeT(self._p))
        if self._q:
            cones.append(clarabel.NonnegativeConeT(self._q))
        cones += [clarabel.SecondOrderConeT(len(m)) for _, m in program.cones]
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.presolve_enable = False  # keeps every row: the data can be updated
        settings.max_iter = CONIC_MAX_ITER
        for key in ("tol_feas", "tol_gap_abs", "tol_gap_rel", "tol_infeas_abs", "tol_infeas_rel"):
            setattr(settings, key, CONIC_TOLERANCE)
        self._b = program.offsets
        self._solver = clarabel.DefaultSolver(
            sp.csc_matrix(np.triu(program.P)),
            np.asarray(program.c, dtype=float),
            sp.csc_matrix(np.vstack(rows)),
            self._b.copy(),
            cones,
            settings,
        )

    def update(
        self,
        *,
        b: np.ndarray | None = None,
        h: np.ndarray | None = None,
        offsets: Sequence[np.ndarray] | None = None,
        c: np.ndarray | None = None,
    ) -> None:
        """New right-hand sides (of the equalities, the inequalities, the cones' ``m_i``)
        or linear cost; the matrices stay as set up."""
        p, q = self._p, self._q
        if b is not None:
            self._b[:p] = b
        if h is not None:
            self._b[p : p + q] = h
        if offsets is not None:
            self._b[p + q :] = np.concatenate(list(offsets))
        self._solver.update(b=self._b, q=None if c is None else np.asarray(c, dtype=float))

    def solve(self) -> Solution:
        """Solve, and check Clarabel's certificate (module docstring)."""
        start = time.perf_counter()
        found = self._solver.solve()
        info = self._solver.get_info()
        solve_time = time.perf_counter() - start
        status = _status(str(found.status), info)
        x, z = np.array(found.x), np.array(found.z)
        freeze(x, z)
        return Solution(
            status=status,
            x=x,
            y=z[: self._p],
            z=z[self._p :],
            iterations=int(found.iterations),
            solve_time=solve_time,
            solver=self.solver,
            raw_status=0 if status is SolverStatus.OPTIMAL else 1,
            message=str(found.status),
        )


def _status(raw: str, info: Any) -> SolverStatus:
    """Our status of Clarabel's, an optimum only with its residuals and gap in bounds."""
    name = raw.rsplit(".", 1)[-1]
    if name == "Solved":
        residuals = max(info.res_primal, info.res_dual)
        gap = min(info.gap_abs, info.gap_rel)
        certified = residuals <= CONIC_TOLERANCE and gap <= CONIC_TOLERANCE
        return SolverStatus.OPTIMAL if certified else SolverStatus.NUMERICAL_ERROR
    if name == "PrimalInfeasible":
        return SolverStatus.INFEASIBLE
    if name == "DualInfeasible":
        return SolverStatus.UNBOUNDED
    if name in ("MaxIterations", "MaxTime"):
        return SolverStatus.MAX_ITER
    return SolverStatus.NUMERICAL_ERROR
