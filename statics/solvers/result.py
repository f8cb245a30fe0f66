"""One result type for every solver call: status, solution, duals, iterations, time.

A re-solve loop (``resolve``: new data, then solve) reads only its :data:`Primal`
part, and the duals when it asks for them (``duals()``).

The failure policy of the library: a solver that stops without an answer
(``MAX_ITER``, ``NUMERICAL_ERROR``) is never reported as a physical outcome
and never silently replaced by another answer. A result that has a status
enum says so in its status (``ForceStatus.NUMERICAL_ERROR``,
``BudgetStatus.SOLVER_FAILED``, ``CapacityStatus.SOLVER_FAILED``); a
computation whose result has no such status raises
:class:`statics.exceptions.SolverError` (:meth:`Solution.require`). Only
``INFEASIBLE`` is an answer about the problem.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from statics.exceptions import SolverError


class SolverStatus(enum.Enum):
    """How a solver call ended."""

    OPTIMAL = "optimal"
    INFEASIBLE = "infeasible"  # the constraints admit no point: an answer about the problem
    UNBOUNDED = "unbounded"  # the objective has no finite optimum
    MAX_ITER = "max_iter"  # the iteration limit was reached first
    NUMERICAL_ERROR = "numerical_error"  # the solver gave up (numerics, invalid settings)

    @property
    def failed(self) -> bool:
        """Whether the solver stopped without deciding the problem."""
        return self in (SolverStatus.MAX_ITER, SolverStatus.NUMERICAL_ERROR)


#: What a re-solve reads of a solver call: its status, ``x`` (a read-only copy) and its
#: iterations (a :class:`Solution`'s fields that a loop over right-hand sides needs).
Primal = tuple[SolverStatus, np.ndarray, int]


@dataclass(frozen=True, eq=False)
class Solution:
    """What one solver call returned.

    For ``min c^T x (+ x^T P x / 2)`` s.t. ``A x = b``, ``G x <= h``, bounds on x.

    Attributes:
        status: how the call ended.
        x: primal solution (n,) (the last iterate unless ``OPTIMAL``), read-only.
        y: duals of the equalities ``A x = b`` (p,), read-only.
        z: duals of the inequalities ``G x <= h`` (q,), >= 0 at an optimum, read-only.
        iterations: solver iterations.
        solve_time: wall time of the solve [s].
        solver: which solver ran (``"piqp dense"``, ``"piqp sparse"``, ``"highs"``).
        raw_status: the solver's own status code.
        message: the solver's own message ("" if it gives none).
    """

    status: SolverStatus
    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    iterations: int
    solve_time: float
    solver: str
    raw_status: int
    message: str = ""

    def __bool__(self) -> bool:
        return self.status is SolverStatus.OPTIMAL

    def require(self, what: str) -> np.ndarray:
        """``x`` if ``OPTIMAL``.

        Raises:
            SolverError: any other status; ``what`` names the computation.
        """
        if self.status is not SolverStatus.OPTIMAL:
            detail = f"{self.status.value} ({self.message})" if self.message else self.status.value
            raise SolverError(f"{self.solver}, {what}", self.raw_status, detail)
        return self.x
