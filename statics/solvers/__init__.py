"""The one solver layer: PIQP and DAQP QPs and LPs (set up from one
:class:`QuadraticProgram`), the HiGHS LP, one result type, the rank rule, and one
certified re-solve loop (:mod:`statics.solvers.family`) shared by the optimal active
sets of a QP family (:class:`ActiveSetCache`) and the optimal vertices of an LP family
(:class:`VertexCache`).

Every solver call returns a :class:`Solution` (a re-solve loop reads its :data:`Primal`
part); the failure policy is in :mod:`statics.solvers.result`.
"""

from statics.model.rank import RANK_TOLERANCE, numerical_rank, rank_from_singular_values
from statics.solvers.active_set import ActiveSetCache, Block, QpOptimum
from statics.solvers.backend import QpSolver, qp_problem
from statics.solvers.conic import ClarabelProblem
from statics.solvers.daqp_ import DaqpProblem
from statics.solvers.family import CertifiedFamily, solve_certified
from statics.solvers.highs import highs_lp
from statics.solvers.lp import simplex, solve_lp
from statics.solvers.piqp_ import PiqpProblem, piqp_matrix, piqp_solver
from statics.solvers.program import DEFAULT_EPS, QuadraticProgram
from statics.solvers.result import Primal, Solution, SolverStatus
from statics.solvers.vertex import LpBatch, LpOptimum, VertexCache

__all__ = [
    "DEFAULT_EPS",
    "RANK_TOLERANCE",
    "ActiveSetCache",
    "Block",
    "CertifiedFamily",
    "ClarabelProblem",
    "DaqpProblem",
    "LpBatch",
    "LpOptimum",
    "PiqpProblem",
    "Primal",
    "QpOptimum",
    "QpSolver",
    "QuadraticProgram",
    "Solution",
    "SolverStatus",
    "VertexCache",
    "highs_lp",
    "numerical_rank",
    "piqp_matrix",
    "piqp_solver",
    "qp_problem",
    "rank_from_singular_values",
    "simplex",
    "solve_certified",
    "solve_lp",
]
