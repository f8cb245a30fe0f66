"""The budget's contact forces for each objective (step 5 of :mod:`.steps`).

The forces ``f`` hold ``G f = -w_ext`` in the design cones (``H f <= 0``) with every
normal force at least ``f_min``; the objective picks them:

- ``min_norm``: ``min ||f||^2`` (a QP), ignoring the joints;
- ``torque_aware``: the smallest largest joint utilisation
  ``u* = min max_j |tau_j| / limit_j`` (an LP), then among the forces with
  ``|tau_j| <= (u* + TORQUE_AWARE_SLACK) limit_j`` the min-norm ones (a second QP),
  so that the answer is unique;
- ``max_margin``: ``max t`` such that every ``f_i - t e_n`` lies in its design cone
  (``t`` [N] is the smallest normal-force slack), with ``|tau_j| <= limit_j`` and
  ``f_n <= MAX_MARGIN_NORMAL_FORCE`` (the bound that keeps the LP bounded where the
  joints do not); when no forces meet every limit, the limits are scaled by the
  torque-aware ``u*``.

A failed solve is a failure status, never replaced by other forces
(:mod:`statics.solvers.result`).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from statics.analysis.forces import ContactForces, ContactForceSolver, ForceStatus, failure_status
from statics.manipulator.budget.options import BudgetObjective, BudgetOptions
from statics.manipulator.budget.steps import Design
from statics.model.grasp import Grasp
from statics.solvers import (
    ClarabelProblem,
    PiqpProblem,
    QuadraticProgram,
    Solution,
    SolverStatus,
    solve_lp,
)
from statics.solvers.vertex import LpBatch

#: Utilisation added to the torque-aware LP optimum when choosing the min-norm forces among them.
TORQUE_AWARE_SLACK = 1e-7
#: Upper bound on each normal force of the max-margin forces [N].
MAX_MARGIN_NORMAL_FORCE = 1e3
#: Forces closer than this (times max(1, |f|)) [N] count as the min-norm forces.
SAME_FORCES_TOLERANCE = 1e-6
#: Largest entry difference between two grasp maps [m or 1] for which one force problem serves both.
SAME_GRASP_TOLERANCE = 1e-12


def lp(
    d: Design,
    w_fixed: np.ndarray,
    *,
    y_equality: np.ndarray,
    y_rows: np.ndarray,
    scale: float,
    maximise: bool,
    y_bounds: tuple[float, float],
    f_max: float = np.inf,
) -> QuadraticProgram:
    """LP over ``x = (f, y)``: ``min -+y`` s.t. ``G f + y y_equality = -w_fixed``, ``C f = 0``,
    ``[H; T; -T] f + y y_rows <= [0; scale lim - g; scale lim + g]``, the normal-force
    bounds and ``y_bounds``."""
    m = d.m
    G_in, h = d.joint_rows(y_rows, scale)
    f_lower, f_upper = d.bounds(f_max)
    c = np.zeros(m + 1)
    c[m] = -1.0 if maximise else 1.0
    A, b = d.equalities(w_fixed, y_equality)
    return QuadraticProgram(
        np.zeros((m + 1, m + 1)),
        c,
        A,
        b,
        G_in,
        h,
        np.append(f_lower, y_bounds[0]),
        np.append(f_upper, y_bounds[1]),
    )


def solve(
    d: Design, program: QuadraticProgram, name: str, shift: np.ndarray | None = None
) -> Solution:
    """``program`` over ``x = f`` or ``(f, y)`` with the design's cones: polyhedral, the
    LP (:func:`statics.solvers.solve_lp`) or QP (PIQP); exact, with the second-order cones
    on ``f`` (on ``f - y shift`` if ``shift``) in Clarabel."""
    if not d.cones:
        if np.any(program.P):
            return PiqpProblem(program, name=name).solve()
        return solve_lp(program, name)
    return ClarabelProblem(program, cone_blocks(d, len(program.c), shift), name=name).solve()


def cone_blocks(d: Design, n: int, shift: np.ndarray | None = None) -> list[np.ndarray]:
    """The design's second-order cone blocks over ``x`` (n,) of which ``f`` comes first
    (``M_i (f - y shift)`` in the cone if ``shift``, ``y = x[m]``)."""
    blocks = []
    for M in d.cones:
        block = np.zeros((len(M), n))
        block[:, : d.m] = M
        if shift is not None:
            block[:, d.m] = -(M @ shift)
        blocks.append(block)
    return blocks


def conic_problem(d: Design, lps: LpBatch, varying: np.ndarray) -> ClarabelProblem:
    """The first of ``lps`` (over ``x = (f, ...)``) with the design's exact cones in
    Clarabel, ``varying`` the entries of ``[A; C]`` its updates may change."""
    n = len(lps.c)
    program = QuadraticProgram(np.zeros((n, n)), lps.c, lps.A[0], lps.b[0], lps.C[0], lps.d[0])
    return ClarabelProblem(program, cone_blocks(d, n), name="capacity", varying=varying)


def utilisation_lp(d: Design, w_ext: np.ndarray) -> Solution:
    """``min y`` s.t. equilibrium, design cones, ``|g + T f| <= y limits``: the
    smallest achievable largest utilisation ``u*``."""
    y_rows = np.r_[np.zeros(d.H.shape[0]), -d.limits]
    program = lp(
        d,
        w_ext,
        y_equality=np.zeros(6),
        y_rows=y_rows,
        scale=0.0,
        maximise=False,
        y_bounds=(0.0, np.inf),
    )
    return solve(d, program, "torque-aware utilisation")


def min_norm_within(d: Design, w_ext: np.ndarray, utilisation: float) -> Solution:
    """Min-norm forces with ``|g + T f| <= utilisation limits`` (and cones, equilibrium)."""
    G_in, h = d.joint_rows(None, utilisation)
    A, b = d.equalities(w_ext)
    program = QuadraticProgram(np.eye(d.m), np.zeros(d.m), A, b, G_in, h, *d.bounds())
    return solve(d, program, "torque-aware forces")


def within(d: Design, f: np.ndarray, utilisation: float) -> bool:
    """Whether forces ``f`` load every joint at most ``utilisation`` of its limit."""
    return bool(np.all(np.abs(d.g + d.T @ f) <= utilisation * d.limits))


def max_margin(d: Design, w_ext: np.ndarray, f_max: float) -> Solution:
    """``max t`` with every ``f_i - t e_n`` in its design cone, within the limits, every
    normal force at most ``f_max``.

    When no forces meet every limit, the limits are scaled by the torque-aware
    ``u*`` (the same problem with the scaled limits).
    """
    e_n = np.zeros(d.m)
    e_n[d.normal] = 1.0
    y_rows = np.r_[-d.H @ e_n, np.zeros(d.T.shape[0])]
    program = lp(
        d,
        w_ext,
        y_equality=np.zeros(6),
        y_rows=y_rows,
        scale=1.0,
        maximise=True,
        y_bounds=(0.0, np.inf),  # t >= 0: the forces themselves lie in the cones
        f_max=f_max,
    )
    solution = solve(d, program, "max-margin forces", e_n)
    if solution.status is not SolverStatus.INFEASIBLE:
        return solution
    utilisation = utilisation_lp(d, w_ext)
    if not utilisation:
        return utilisation
    h = d.joint_h(float(utilisation.x[-1]) + TORQUE_AWARE_SLACK)
    return solve(d, dataclasses.replace(program, h=h), "max-margin forces", e_n)


@dataclass(frozen=True)
class Forces:
    """The forces of the objective, and the min-norm forces they are compared with."""

    chosen: ContactForces
    min_norm: ContactForces

    @property
    def same_as_min_norm(self) -> bool:
        """Whether the two are equal to :data:`SAME_FORCES_TOLERANCE` (relative to max(1 N, f))."""
        a, b = self.chosen.forces, self.min_norm.forces
        scale = max(1.0, float(np.max(np.abs(b))))
        return bool(np.max(np.abs(a - b)) <= SAME_FORCES_TOLERANCE * scale)


class ForceProblems:
    """The min-norm contact-force problem kept from one configuration to the next (a
    sweep): while the grasp map stays the same (to :data:`SAME_GRASP_TOLERANCE`; the
    object is fixed in the hand), each wrench is re-solved with PIQP's ``update``.

    The torque-aware and max-margin LPs are set up at every configuration: their
    matrices hold ``T(q)``, and their optimal forces are not unique, so only the same
    setup reproduces the one-configuration budget's forces to 1e-9. (The capacity LPs
    are certified vertices, unique optima: :mod:`.capacity`.)
    """

    def __init__(self) -> None:
        self._solver: ContactForceSolver | None = None

    def force_solver(
        self, grasp: Grasp, options: BudgetOptions, C: np.ndarray
    ) -> ContactForceSolver:
        """The kept solver if it fits ``grasp``, the options and the internal constraint
        ``C`` (:class:`~statics.manipulator.budget.steps.Design`), else a new one."""
        f_min = options.min_normal_force
        bounds = None if f_min == 0.0 else (f_min, np.inf)  # None: the solver's own f_n >= 0
        solver = self._solver
        if (
            solver is None
            or solver.approximation is not options.cone
            or solver.edges != options.edges
            or solver.normal_bounds[0, 0] != f_min
            or not np.array_equal(solver.internal_constraint, C)
            or not same_grasp(solver.grasp, grasp)
        ):
            solver = ContactForceSolver(
                grasp,
                cone=options.cone,
                edges=options.edges,
                normal_bounds=bounds,
                internal_constraint=C,
            )
            self._solver = solver
        return solver


def same_grasp(a: Grasp, b: Grasp) -> bool:
    """Same contacts (models, friction) and grasp maps equal to :data:`SAME_GRASP_TOLERANCE`."""
    if a is b:
        return True
    same_contacts = len(a) == len(b) and all(
        (x.model, x.mu, x.gamma) == (y.model, y.mu, y.gamma) for x, y in zip(a.contacts, b.contacts)
    )
    return same_contacts and bool(
        np.max(np.abs(a.grasp_map() - b.grasp_map())) <= SAME_GRASP_TOLERANCE
    )


def forces(
    grasp: Grasp,
    d: Design,
    w_ext: np.ndarray,
    options: BudgetOptions,
    problems: ForceProblems | None = None,
) -> Forces:
    """Min-norm forces (the exact optimum of PIQP's active set where that certifies it,
    as in a sweep); for the other objectives, then theirs. ``problems`` keeps the
    min-norm problem from one configuration to the next; the default is a new one."""
    start = time.perf_counter()
    problems = ForceProblems() if problems is None else problems
    min_norm = problems.force_solver(grasp, options, d.C).solve(w_ext, polish=True)
    if options.objective is BudgetObjective.MIN_NORM or not min_norm:
        return Forces(min_norm, min_norm)
    iterations = min_norm.iterations
    if options.objective is BudgetObjective.TORQUE_AWARE:
        u = utilisation_lp(d, w_ext)
        bound = float(u.x[-1]) + TORQUE_AWARE_SLACK
        if u and within(d, min_norm.forces, bound):  # the least norm of all: the answer
            return Forces(dataclasses.replace(min_norm, objective=options.objective), min_norm)
        solution = min_norm_within(d, w_ext, bound) if u else u
        iterations += u.iterations + (solution.iterations if u else 0)
        f = solution.x[: d.m]
        margin = -float(np.max(d.H @ f))
    else:
        solution = max_margin(d, w_ext, MAX_MARGIN_NORMAL_FORCE)
        iterations += solution.iterations
        f, margin = solution.x[: d.m], float(solution.x[-1])
    chosen = ContactForces(
        status=ForceStatus.OPTIMAL if solution else failure_status(solution.status),
        forces=f,
        w_ext=w_ext.copy(),
        residual_wrench=d.G @ f + w_ext,
        margin=margin,
        objective=options.objective,
        approximation=options.cone,
        edges=options.edges,
        solve_time=time.perf_counter() - start,
        iterations=iterations,
        grasp=grasp,
    )
    return Forces(chosen, min_norm)
