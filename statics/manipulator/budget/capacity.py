"""The budget's capacity (step 7 of :mod:`.steps`): the largest load held at q.

The largest object mass, or scale ``y`` of a task-wrench direction, with
``G f + y direction = -w_fixed`` for forces ``f`` free in the design cones, with
every normal force at least ``f_min`` and every joint within its effort limit
(an LP), and which constraints bind. N configurations of one grasp are solved
together: each LP's unique optimum is certified by an optimal vertex kept from
earlier ones (:mod:`statics.solvers.vertex`), the others go to PIQP (HiGHS where PIQP
cannot decide: :func:`statics.solvers.solve_lp`), whose vertices are kept.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from statics.manipulator.budget.objectives import conic_problem
from statics.manipulator.budget.options import BudgetOptions
from statics.manipulator.budget.result import CAPACITY_CEILING, Capacity, CapacityStatus
from statics.manipulator.budget.steps import BINDING_TOLERANCE, Design, Loads, to_object
from statics.model.grasp import Grasp
from statics.solvers import QuadraticProgram, SolverStatus, solve_lp
from statics.solvers.vertex import LpBatch, LpOptimum, VertexCache

#: Relative distance below :data:`CAPACITY_CEILING` at which a capacity counts as unbounded.
CEILING_TOLERANCE = 1e-9


def capacity_lps(
    d: Design, T: np.ndarray, g: np.ndarray, direction: np.ndarray, w_fixed: np.ndarray
) -> LpBatch:
    """The capacity LPs of N configurations of one grasp, over ``x = (f, y)``:
    ``min -y`` s.t. ``G f + y direction_i = -w_fixed_i``, ``C f = 0``, ``H f <= 0``,
    ``|g_i + T_i f| <= limits``, ``f_n >= f_min`` and ``0 <= y <= CAPACITY_CEILING``,
    every inequality a row of ``C x <= d``. ``T`` (N, nv, m), ``g`` (N, nv),
    ``direction`` and ``w_fixed`` (N, 6)."""
    N, nv, m = T.shape
    faces, k, p = d.H.shape[0], len(d.normal), len(d.C)
    bounds = faces + 2 * nv
    C = np.zeros((N, bounds + k + 2, m + 1))
    C[:, :faces, :m] = d.H
    C[:, faces : faces + nv, :m] = T
    np.negative(T, out=C[:, faces + nv : bounds, :m])
    C[:, bounds + np.arange(k), d.normal] = -1.0
    C[:, -2, m], C[:, -1, m] = -1.0, 1.0
    h = np.zeros((N, bounds + k + 2))
    h[:, faces : faces + nv] = d.limits - g
    h[:, faces + nv : bounds] = d.limits + g
    h[:, bounds : bounds + k] = -d.f_min
    h[:, -1] = CAPACITY_CEILING
    A = np.zeros((N, 6 + p, m + 1))
    A[:, :6, :m] = d.G
    A[:, :6, m] = direction
    A[:, 6:, :m] = d.C
    c = np.zeros(m + 1)
    c[m] = -1.0
    return LpBatch(c, A, np.hstack([-w_fixed, np.zeros((N, p))]), C, h)


def solve_capacity(
    lps: LpBatch, vertices: VertexCache | None
) -> tuple[list[CapacityStatus], np.ndarray]:
    """Status (BOUNDED, NONE or SOLVER_FAILED) and optimum ``x`` (N, n) of each LP
    (``x = (f, y)`` for the capacity's): the unique optimum certified by an active set of
    ``vertices``, or else PIQP's (replaced by its exact vertex when its own active set
    certifies it, which ``vertices`` then keeps; :mod:`statics.solvers.vertex`). With
    ``vertices`` None every LP goes to PIQP and its answer stays (for LPs whose optima
    rarely recur, which pay more for the certificates than for the solves)."""
    statuses = [CapacityStatus.BOUNDED] * len(lps)
    n = len(lps.c)
    free = np.full(n, np.inf)
    found: dict[int, np.ndarray] = {}

    def solve_one(i: int) -> LpOptimum | None:
        program = QuadraticProgram(
            np.zeros((n, n)), lps.c, lps.A[i], lps.b[i], lps.C[i], lps.d[i], -free, free
        )
        solution = solve_lp(program, "capacity")
        if solution.status is SolverStatus.INFEASIBLE:
            statuses[i] = CapacityStatus.NONE
        elif not solution:
            statuses[i] = CapacityStatus.SOLVER_FAILED
        else:
            found[i] = solution.x
            return solution.x, solution.z
        return None

    if vertices is None:
        X = np.zeros((len(lps), n))
        for i in range(len(lps)):
            solve_one(i)
        certified = np.zeros(len(lps), dtype=bool)
    else:
        certified, X = vertices.solve(lps, solve_one)
    for i, x in found.items():
        if not certified[i]:
            X[i] = x
    return statuses, X


def solve_conic(d: Design, lps: LpBatch) -> tuple[list[CapacityStatus], np.ndarray]:
    """Status and optimum of each capacity problem with the exact cones (second-order cone
    programs in Clarabel: no vertex to certify), one problem set up for all and updated
    with each one's matrices and right-hand sides (one sparsity pattern: the entries that
    differ among them are kept in it)."""
    statuses, X = [], np.zeros((len(lps), len(lps.c)))
    varying = np.vstack([np.any(lps.A != lps.A[0], axis=0), np.any(lps.C != lps.C[0], axis=0)])
    problem = conic_problem(d, lps, varying)
    for i in range(len(lps)):
        if i:
            problem.update(A=lps.A[i], G=lps.C[i], b=lps.b[i], h=lps.d[i])
        solution = problem.solve()
        if solution.status is SolverStatus.INFEASIBLE:
            statuses.append(CapacityStatus.NONE)
        elif not solution:
            statuses.append(CapacityStatus.SOLVER_FAILED)
        else:
            statuses.append(CapacityStatus.BOUNDED)
            X[i] = solution.x
    return statuses, X


@dataclass(frozen=True)
class Capacities:
    """Capacities of N configurations: statuses, values (N,) and what binds them,
    joints (N, nv) and contacts (N, k), as booleans."""

    status: list[CapacityStatus]
    value: np.ndarray
    binding_joints: np.ndarray
    binding_contacts: np.ndarray


def capacities(
    d: Design,
    T: np.ndarray,
    g: np.ndarray,
    direction: np.ndarray,
    w_fixed: np.ndarray,
    vertices: VertexCache | None,
) -> Capacities:
    """Largest ``y`` with ``G f + y direction = -w_fixed`` within the design cones, the
    minimum normal force and every limit (the forces free), at N configurations of one
    grasp (``T`` (N, nv, m), ``g`` (N, nv); ``direction``, ``w_fixed`` (N, 6))."""
    lps = capacity_lps(d, T, g, direction, w_fixed)
    statuses, X = solve_capacity(lps, vertices) if not d.cones else solve_conic(d, lps)
    f, y = X[:, : d.m], np.maximum(X[:, d.m], 0.0) + 0.0  # y >= 0; no -0.0
    bounded = np.array([s is CapacityStatus.BOUNDED for s in statuses])
    y[~bounded] = 0.0
    at_ceiling = bounded & (y >= CAPACITY_CEILING * (1.0 - CEILING_TOLERANCE))
    for i in np.flatnonzero(at_ceiling):
        statuses[i] = CapacityStatus.UNBOUNDED
    binding = bounded & ~at_ceiling
    utilisation = np.abs(g + (T @ f[..., None])[..., 0]) / d.limits
    joints = binding[:, None] & (utilisation >= 1.0 - BINDING_TOLERANCE)
    scale = np.maximum(1.0, np.abs(f).max(axis=1))
    margins = d.margins(f)
    contacts = binding[:, None] & (margins <= BINDING_TOLERANCE * scale[:, None])
    return Capacities(statuses, y, joints, contacts)


def capacity_loads(
    options: BudgetOptions, loads: Loads, oRw: np.ndarray
) -> tuple[np.ndarray, np.ndarray, str]:
    """The capacity's direction and fixed load (object axes, like ``loads``) and its quantity."""
    if options.capacity_direction is None:
        return loads.per_kg, loads.task_o, "mass"
    direction = to_object(oRw, options.capacity_direction)
    return direction, options.object_mass * loads.per_kg, "task_wrench_scale"


def capacity_at(
    grasp: Grasp,
    d: Design,
    options: BudgetOptions,
    loads: Loads,
    oRw: np.ndarray,
    joint_names: Sequence[str],
) -> Capacity:
    """The capacity at one configuration (:func:`capacities`)."""
    direction, w_fixed, quantity = capacity_loads(options, loads, oRw)
    found = capacities(
        d, d.T[None], d.g[None], direction[None], w_fixed[None], VertexCache(capacity=0)
    )
    names = [c.name or f"contact {i}" for i, c in enumerate(grasp.contacts)]
    return Capacity(
        found.status[0],
        float(found.value[0]),
        quantity,
        tuple(n for n, b in zip(joint_names, found.binding_joints[0]) if b),
        tuple(n for n, b in zip(names, found.binding_contacts[0]) if b),
    )
