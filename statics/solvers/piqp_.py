"""PIQP (proximal interior point) QPs and LPs, set up once and re-solved after ``update``
(or with ``resolve``, which reads only the primal part of the solve).

Problem form (PIQP >= 0.7, whose ``setup`` takes nine arguments, with the
two-sided ``h_l <= G x <= h_u``; only the upper side is used here):

    min  x^T P x / 2 + c^T x   s.t.   A x = b,   G x <= h,   x_l <= x <= x_u.

Dense matrices go to PIQP's dense interface in Fortran order; ``sparse=True``
uses its sparse interface (CSC), faster for large block-diagonal problems.
"""

from __future__ import annotations

import re
import time

import numpy as np
import piqp
import scipy.sparse as sp

from statics.solvers.program import DEFAULT_EPS, QuadraticProgram
from statics.solvers.result import Primal, Solution, SolverStatus
from statics.validation import freeze

#: Lowest PIQP accepted: ``setup`` and ``update`` take ``h_l`` and ``h_u`` (nine
#: arguments) from 0.6, and 0.6 stops at its iteration limit on infeasible
#: contact-force problems where 0.7 reports them infeasible.
PIQP_MIN_VERSION = (0, 7)
#: PIQP's relative tolerances as a fraction of its absolute one, ``eps`` (its stopping
#: test adds ``eps_rel`` times the size of the data: a tenth keeps that below ``eps`` up to 10).
RELATIVE_EPS = 0.1

_STATUS = {
    piqp.PIQP_SOLVED: SolverStatus.OPTIMAL,
    piqp.PIQP_PRIMAL_INFEASIBLE: SolverStatus.INFEASIBLE,
    piqp.PIQP_DUAL_INFEASIBLE: SolverStatus.UNBOUNDED,
    piqp.PIQP_MAX_ITER_REACHED: SolverStatus.MAX_ITER,
}


def check_piqp_version(version: str) -> None:
    """Refuse a PIQP older than :data:`PIQP_MIN_VERSION`.

    Raises:
        ImportError: the version is older (or unreadable), with the pip command that fixes it.
    """
    match = re.match(r"(\d+)\.(\d+)", version)
    if match is None or (int(match[1]), int(match[2])) < PIQP_MIN_VERSION:
        wanted = ".".join(map(str, PIQP_MIN_VERSION))
        raise ImportError(
            f"statics needs piqp >= {wanted} (its nine-argument setup), found {version!r}: "
            f"pip install 'piqp>={wanted}'"
        )


check_piqp_version(piqp.__version__)


def piqp_solver(
    eps: float = DEFAULT_EPS, max_iter: int = 200, sparse: bool = False
) -> piqp.DenseSolver | piqp.SparseSolver:
    """A quiet PIQP solver (dense, or sparse) with the given tolerance and iteration limit."""
    solver = piqp.SparseSolver() if sparse else piqp.DenseSolver()
    solver.settings.verbose = False
    solver.settings.eps_abs = eps
    solver.settings.eps_rel = eps * RELATIVE_EPS
    # The duality gap to the same tolerance: PIQP's default (1e-8) stops the sparse
    # interface with forces off by up to 3e-5 N on 5 to 16 soft fingers.
    solver.settings.eps_duality_gap_abs = eps
    solver.settings.eps_duality_gap_rel = eps * RELATIVE_EPS
    solver.settings.max_iter = max_iter
    return solver


def piqp_matrix(a: np.ndarray, sparse: bool) -> np.ndarray | sp.csc_matrix:
    """``a`` as PIQP's sparse (CSC) or dense (Fortran-ordered float) interface takes it."""
    return sp.csc_matrix(a) if sparse else np.asfortranarray(a, dtype=float)


class PiqpProblem:
    """One QP (or LP, ``P = 0``) in PIQP, set up once; :meth:`update` then :meth:`solve`
    (or :meth:`resolve`).

    Args:
        program: the problem's data (copied into PIQP).
        sparse: PIQP's sparse interface instead of the dense one.
        eps, max_iter: tolerance and iteration limit.
        name: what the problem computes, in messages (``"contact forces"``...).
    """

    def __init__(
        self,
        program: QuadraticProgram,
        *,
        sparse: bool = False,
        eps: float = DEFAULT_EPS,
        max_iter: int = 200,
        name: str = "qp",
    ) -> None:
        self.name = name
        self.sparse = sparse
        self.solver = f"piqp {'sparse' if sparse else 'dense'}"
        A, G = program.A, program.G
        self._p = 0 if A is None else A.shape[0]
        self._piqp = piqp_solver(eps, max_iter, sparse)
        self._piqp.setup(
            piqp_matrix(program.P, sparse),
            program.c,
            None if A is None else piqp_matrix(A, sparse),
            program.b,
            None if G is None else piqp_matrix(G, sparse),
            None,
            program.h,
            program.x_lower,
            program.x_upper,
        )

    def update(
        self,
        *,
        c: np.ndarray | None = None,
        b: np.ndarray | None = None,
        h: np.ndarray | None = None,
        x_lower: np.ndarray | None = None,
        x_upper: np.ndarray | None = None,
    ) -> None:
        """New right-hand sides, bounds or linear cost; the matrices stay as set up."""
        self._piqp.update(c=c, b=b, h_u=h, x_l=x_lower, x_u=x_upper)

    def solve(self) -> Solution:
        """Solve from the current data (PIQP re-uses its factorisation structure)."""
        start = time.perf_counter()
        raw_status = self._piqp.solve()
        solve_time = time.perf_counter() - start
        status, code, message = _STATUSES[raw_status.value]
        result = self._piqp.result
        x = result.x.copy()  # copies: the next solve overwrites PIQP's
        freeze(x)
        y, z = self.duals()
        return Solution(
            status=status,
            x=x,
            y=y,
            z=z,
            iterations=result.info.iter,
            solve_time=solve_time,
            solver=self.solver,
            raw_status=code,
            message=message,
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
        """:meth:`update`, then solve, reading only what a re-solve loop needs (no duals,
        times or messages: :meth:`duals` reads the duals of this solve until the next)."""
        self._piqp.update(c=c, b=b, h_u=h, x_l=x_lower, x_u=x_upper)
        raw_status = self._piqp.solve()
        result = self._piqp.result
        x = result.x.copy()
        freeze(x)
        return _STATUSES[raw_status.value][0], x, result.info.iter

    def duals(self) -> tuple[np.ndarray, np.ndarray]:
        """Read-only copies of the last solve's duals: of the equalities, of the inequalities."""
        result = self._piqp.result
        yz = np.concatenate((result.y, result.z_u))
        freeze(yz)
        return yz[: self._p], yz[self._p :]


#: Our status, PIQP's code and its name, for each of PIQP's status codes.
_STATUSES = {
    int(raw.value): (_STATUS.get(raw, SolverStatus.NUMERICAL_ERROR), int(raw.value), raw.name)
    for raw in piqp.Status.__members__.values()
}
