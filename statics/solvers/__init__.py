"""The one solver layer: PIQP and DAQP QPs and LPs, the HiGHS LP, one result type, the rank
rule, and certified re-use of active sets across a family of QPs.

Every solver call returns a :class:`Solution` (a re-solve loop reads its :data:`Primal`
part); the failure policy is in :mod:`statics.solvers.result`.
"""

from statics.model.rank import RANK_TOLERANCE, numerical_rank, rank_from_singular_values
from statics.solvers.active_set import ActiveSetCache, Block, Optimum, solve_family
from statics.solvers.backend import QpSolver, qp_problem
from statics.solvers.daqp_ import DaqpProblem
from statics.solvers.highs import highs_lp
from statics.solvers.piqp_ import PiqpProblem, piqp_matrix, piqp_solver
from statics.solvers.result import Primal, Solution, SolverStatus

__all__ = [
    "RANK_TOLERANCE",
    "ActiveSetCache",
    "Block",
    "DaqpProblem",
    "Optimum",
    "PiqpProblem",
    "Primal",
    "QpSolver",
    "Solution",
    "SolverStatus",
    "highs_lp",
    "numerical_rank",
    "piqp_matrix",
    "piqp_solver",
    "qp_problem",
    "rank_from_singular_values",
    "solve_family",
]
