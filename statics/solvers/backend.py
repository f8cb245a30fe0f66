"""Which QP solver a problem is built in: PIQP (the default) or DAQP (optional, small dense)."""

from __future__ import annotations

from typing import Any

from statics.choices import Choice
from statics.solvers.daqp_ import DaqpProblem
from statics.solvers.piqp_ import PiqpProblem
from statics.solvers.program import QuadraticProgram


class QpSolver(Choice):
    """A QP solver of the solver layer."""

    PIQP = "piqp"  # proximal interior point, dense or sparse: every size
    DAQP = "daqp"  # dual active set, dense: small problems (the ``fast`` extra)


def qp_problem(
    solver: QpSolver, program: QuadraticProgram, *, sparse: bool = False, **options: Any
) -> PiqpProblem | DaqpProblem:
    """``program`` set up in ``solver`` (``sparse`` is PIQP's; DAQP is always dense);
    ``options``: ``eps``, ``max_iter``, ``name``."""
    if solver is QpSolver.DAQP:
        return DaqpProblem(program, **options)
    return PiqpProblem(program, sparse=sparse, **options)
