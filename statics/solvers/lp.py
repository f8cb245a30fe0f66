"""Linear programs that decide: PIQP first, HiGHS's dual simplex where PIQP cannot.

An interior-point method stops at its iteration limit on degenerate LPs (a feasible set
of one point, a load exactly at a vertex change) that a simplex method decides at once,
and may even call such an LP infeasible: PIQP 0.7 reports ``PRIMAL_INFEASIBLE`` for a
feasible set without interior (the largest torque about the line through two point
contacts: the one feasible value is 0). :func:`solve_lp` solves an LP (a
:class:`QuadraticProgram` with ``P = 0``) with PIQP and, when PIQP stops without an
answer (``MAX_ITER``, ``NUMERICAL_ERROR``) or says it is infeasible, again with HiGHS
(:func:`statics.solvers.highs_lp`, tight tolerances): its answer, a vertex or a proof of
infeasibility, replaces PIQP's. ``SOLVER_FAILED`` then means that neither decided.
The :class:`Solution`'s ``solver`` says which answered; its ``z`` are the multipliers
``>= 0`` of ``G x <= h`` in both cases.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from statics.solvers.highs import highs_lp
from statics.solvers.piqp_ import PiqpProblem
from statics.solvers.program import QuadraticProgram
from statics.solvers.result import Solution, SolverStatus
from statics.validation import freeze


def solve_lp(program: QuadraticProgram, name: str = "lp") -> Solution:
    """The LP ``program`` solved by PIQP, or by HiGHS where PIQP fails or finds it
    infeasible (module)."""
    solution = PiqpProblem(program, name=name).solve()
    if solution.status is not SolverStatus.INFEASIBLE and not solution.status.failed:
        return solution
    return simplex(program)


def simplex(program: QuadraticProgram) -> Solution:
    """The LP ``program`` solved by HiGHS's dual simplex, its multipliers of ``G x <= h``
    as ``z >= 0`` (HiGHS's marginals are their negatives)."""
    n = len(program.c)
    lower = np.full(n, -np.inf) if program.x_lower is None else program.x_lower
    upper = np.full(n, np.inf) if program.x_upper is None else program.x_upper
    bounds = [
        (None if np.isinf(lo) else float(lo), None if np.isinf(hi) else float(hi))
        for lo, hi in zip(lower, upper)
    ]
    found = highs_lp(
        program.c,
        A_ub=program.G,
        b_ub=program.h,
        A_eq=program.A,
        b_eq=program.b,
        bounds=bounds,
    )
    z = -found.z
    freeze(z)
    return dataclasses.replace(found, z=z)
