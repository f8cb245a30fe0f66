"""Second-order-cone programs with Clarabel: the exact friction cones.

    min  x^T P x / 2 + c^T x   s.t.   A x = b,   G x <= h,   x_l <= x <= x_u,
         M_i x in Q^{k_i},

``Q^k = {u : u_0 >= ||(u_1, ..., u_{k-1})||}``: a :class:`QuadraticProgram` and the
blocks ``M_i``. :class:`ClarabelProblem` sets it up once in Clarabel (an interior-point
solver for conic programs, Goulart and Chen 2024) and re-solves it after new right-hand
sides, bounds or cost (Clarabel's data update: its factorisation's structure is kept),
with the interface of :class:`statics.solvers.PiqpProblem` (``update``, ``solve``,
``resolve``, ``duals``).

A solve is accepted as ``OPTIMAL`` only with Clarabel's own certificate below the
tolerances: primal and dual residuals at most :data:`CONIC_TOLERANCE` and a duality
gap at most :data:`CONIC_TOLERANCE` (absolute, or relative to the objective), else it
is a solver failure (:mod:`statics.solvers.result`).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np
import scipy.sparse as sp

from statics.exceptions import MissingDependencyError, ShapeError
from statics.solvers.program import QuadraticProgram
from statics.solvers.result import Primal, Solution, SolverStatus
from statics.validation import freeze

#: Clarabel's feasibility and gap tolerances, and the certificate's bound on them.
CONIC_TOLERANCE = 1e-10
#: Clarabel's tolerance of an infeasibility certificate (its default).
INFEASIBILITY_TOLERANCE = 1e-8
#: Clarabel's iteration limit.
CONIC_MAX_ITER = 200


def _clarabel() -> Any:
    try:
        import clarabel
    except ImportError as error:  # pragma: no cover - clarabel is a core dependency
        raise MissingDependencyError("clarabel", "exact") from error
    return clarabel


class ClarabelProblem:
    """One second-order-cone program (module) in Clarabel, set up once.

    Args:
        program: the equalities, inequalities, bounds and cost.
        cones: the blocks ``M_i`` (k_i, n), k_i >= 2: ``M_i x`` in Q^{k_i}.
        name: what the problem computes, in messages.
        varying: the entries of ``[A; G]`` (p + g, n) that :meth:`update` may change
            (kept in Clarabel's sparsity pattern even where they are zero here, so that
            a family of problems of one structure is set up once); None: none.

    Raises:
        MissingDependencyError: Clarabel is not installed.
        ShapeError: a cone block of the wrong shape.
    """

    def __init__(
        self,
        program: QuadraticProgram,
        cones: Sequence[np.ndarray],
        *,
        name: str = "conic",
        varying: np.ndarray | None = None,
    ) -> None:
        clarabel = _clarabel()
        self.name, self.solver = name, "clarabel"
        n = len(program.c)
        for i, M in enumerate(cones):
            if M.ndim != 2 or M.shape[1] != n or M.shape[0] < 2:
                raise ShapeError(f"cones[{i}]", M.shape, f"(k >= 2, {n})")
        lower = np.full(n, -np.inf) if program.x_lower is None else program.x_lower
        upper = np.full(n, np.inf) if program.x_upper is None else program.x_upper
        self._lower_rows, self._upper_rows = np.isfinite(lower), np.isfinite(upper)
        eye = np.eye(n)
        A = np.zeros((0, n)) if program.A is None else program.A
        G = np.zeros((0, n)) if program.G is None else program.G
        inequalities = np.vstack([G, -eye[self._lower_rows], eye[self._upper_rows]])
        self._p, self._q = len(A), len(inequalities)
        self._b = np.concatenate(
            [
                np.zeros(0) if program.b is None else program.b,
                np.zeros(0) if program.h is None else program.h,
                -lower[self._lower_rows],
                upper[self._upper_rows],
                np.zeros(sum(len(M) for M in cones)),
            ]
        )
        kinds: list[Any] = [clarabel.ZeroConeT(self._p)] if self._p else []
        kinds += [clarabel.NonnegativeConeT(self._q)] if self._q else []
        kinds += [clarabel.SecondOrderConeT(len(M)) for M in cones]
        matrix = np.vstack([A, inequalities, *(-M for M in cones)])
        pattern = matrix != 0.0
        if varying is not None:
            pattern[: len(A) + len(G)] |= varying
        self._matrix = matrix
        self._cols, self._rows = np.nonzero(pattern.T)  # Clarabel's (CSC) order of entries
        self._solver = clarabel.DefaultSolver(
            sp.csc_matrix(np.triu(program.P)),
            np.array(program.c, dtype=float),
            sp.csc_matrix(
                (matrix[self._rows, self._cols], (self._rows, self._cols)), shape=matrix.shape
            ),
            self._b.copy(),
            kinds,
            _settings(clarabel),
        )
        self._h = len(G)
        self._z = np.zeros(len(self._b))

    def update(
        self,
        *,
        c: np.ndarray | None = None,
        b: np.ndarray | None = None,
        h: np.ndarray | None = None,
        x_lower: np.ndarray | None = None,
        x_upper: np.ndarray | None = None,
        A: np.ndarray | None = None,
        G: np.ndarray | None = None,
    ) -> None:
        """New right-hand sides, bounds, linear cost, or matrices ``A`` (p, n) and ``G``
        (g, n) that differ from the first only in the ``varying`` entries."""
        p, g = self._p, self._h
        if b is not None:
            self._b[:p] = b
        if h is not None:
            self._b[p : p + g] = h
        lower_rows = int(self._lower_rows.sum())
        if x_lower is not None:
            self._b[p + g : p + g + lower_rows] = -x_lower[self._lower_rows]
        if x_upper is not None:
            self._b[p + g + lower_rows : p + self._q] = x_upper[self._upper_rows]
        data: dict[str, np.ndarray] = {"b": self._b}
        if c is not None:
            data["q"] = np.asarray(c, dtype=float)
        if A is not None or G is not None:
            if A is not None:
                self._matrix[:p] = A
            if G is not None:
                self._matrix[p : p + g] = G
            data["A"] = self._matrix[self._rows, self._cols]
        self._solver.update(**data)

    def solve(self) -> Solution:
        """Solve, and check Clarabel's certificate (module docstring)."""
        start = time.perf_counter()
        found = self._solver.solve()
        status = _status(str(found.status), self._solver.get_info())
        x, z = np.array(found.x), np.array(found.z)
        freeze(x, z)
        self._z = z
        return Solution(
            status=status,
            x=x,
            y=z[: self._p],
            z=z[self._p : self._p + self._h],
            iterations=int(found.iterations),
            solve_time=time.perf_counter() - start,
            solver=self.solver,
            raw_status=0 if status is SolverStatus.OPTIMAL else 1,
            message=str(found.status),
        )

    def resolve(self, **data: np.ndarray | None) -> Primal:
        """:meth:`update`, then :meth:`solve`: the status, ``x`` and the iterations."""
        self.update(**data)
        solution = self.solve()
        return solution.status, solution.x, solution.iterations

    def duals(self) -> tuple[np.ndarray, np.ndarray]:
        """The last solve's duals: of the equalities, of the rows of ``G x <= h``."""
        return self._z[: self._p], self._z[self._p : self._p + self._h]


def _settings(clarabel: Any) -> Any:
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.presolve_enable = False  # keeps every row: the data can be updated
    settings.max_iter = CONIC_MAX_ITER
    for key in ("tol_feas", "tol_gap_abs", "tol_gap_rel"):
        setattr(settings, key, CONIC_TOLERANCE)
    for key in ("tol_infeas_abs", "tol_infeas_rel"):
        setattr(settings, key, INFEASIBILITY_TOLERANCE)
    return settings


def _status(raw: str, info: Any) -> SolverStatus:
    """Our status of Clarabel's, an optimum only with its residuals and gap in bounds."""
    name = raw.rsplit(".", 1)[-1]
    if name == "Solved":
        residuals = max(info.res_primal, info.res_dual)
        gap = min(info.gap_abs, info.gap_rel)
        certified = residuals <= CONIC_TOLERANCE and gap <= CONIC_TOLERANCE
        return SolverStatus.OPTIMAL if certified else SolverStatus.NUMERICAL_ERROR
    if name in ("PrimalInfeasible", "AlmostPrimalInfeasible"):  # the latter: its reduced
        return SolverStatus.INFEASIBLE  # tolerance; a caller can check (least violation)
    if name == "DualInfeasible":
        return SolverStatus.UNBOUNDED
    if name in ("MaxIterations", "MaxTime"):
        return SolverStatus.MAX_ITER
    return SolverStatus.NUMERICAL_ERROR
