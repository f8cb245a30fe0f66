"""Wrench capacity: the extra loads, in every direction, that an arm and hand resist at q.

The set of extra wrenches ``w = (F, M)`` (world axes, about the object's centre) that
the grasp resists on top of the object's weight and the task load ``w_ext``
(Murray, Li and Sastry 1994, ch. 5, for the grasp statics)::

    W(q) = { w : exists f in the design cones (mu / S, gamma / S), G f = -(w_ext + w_o),
                 C f = 0, f_n >= f_min, |g(q) + T f| <= tau_max }

(``w_o`` the wrench in the object's axes, ``C f = 0`` the passive internal forces kept
out as in the budget) is convex, and a polytope with polyhedral cones. Three numbers
describe it:

- the **extent** along a unit direction u, ``rho(u) = max {y >= 0 : y u in W}``, the
  largest extra load along u [N or N m]: the budget's capacity LP with u for its
  direction (:func:`statics.manipulator.budget.capacity.capacities`, one
  implementation), so that the budget's mass capacity is ``m + rho(g / |g|) / |g|``;
  one LP per direction (their optima seldom recur: no vertex is kept for the next);
- the **margins**, the radius of the largest ball of extra forces (no extra torque), and
  of extra torques (no extra force), that the grasp resists in every direction: the
  inradius ``r = min_{|u| = 1} h(u)`` about the origin of the force (torque) slice,
  ``h(u) = max {u . F : (F, 0) in W}`` one LP, found by the expanding-polytope search
  of the L-infinity epsilon (:func:`statics.analysis.quality.search.inradius_search`),
  which bounds it from both sides;
- the **force polytope**, the force slice itself as vertices and faces.

With a rigid attachment (``ContactModel.RIGID``: a payload or a tool bolted to the
flange, any wrench) the force slice is an arm's force polytope
``{F : t_min <= g(q) + J^T F_r <= t_max}`` (with gravity as a bias; Skuric, Padois and
Daney 2021) for the force ``F_r = -F`` the robot applies.
"""

from __future__ import annotations

import dataclasses
import enum
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.spatial import ConvexHull, HalfspaceIntersection, QhullError

from statics.analysis.quality.search import (
    InradiusSearch,
    SearchStatus,
    hull_search,
    inradius_search,
    simplex_directions,
)
from statics.exceptions import InvalidValueError, SolverError
from statics.manipulator.budget import steps
from statics.manipulator.budget.capacity import capacities, solve_capacity, solve_conic
from statics.manipulator.budget.document import inputs_document
from statics.manipulator.budget.objectives import utilisation_lp
from statics.manipulator.budget.options import BudgetOptions
from statics.manipulator.budget.result import CAPACITY_CEILING, Capacity, CapacityStatus
from statics.manipulator.torques import velocity_names
from statics.solvers import QuadraticProgram, SolverStatus, solve_lp
from statics.solvers.vertex import LpBatch
from statics.types import HeldObject, Robot
from statics.validation import as_array, freeze, read_only

#: Name and version of the JSON document of :meth:`WrenchCapacity.to_dict`.
CAPACITY_SCHEMA = "grasp-statics.capacity/1"
#: The margins' search stops when its bounds are this close, relative to the largest
#: support point (the heights are LP optima, exact to PIQP's tolerance).
MARGIN_TOLERANCE = 1e-9
#: The same with exact cones, whose slices are curved: the search's inner polytope
#: approaches them only as fast as its facets shrink (their heights are second-order
#: cone programs, exact to Clarabel's tolerance).
EXACT_MARGIN_TOLERANCE = 1e-6
#: Facets whose normals each step of the margins' search asks (fewer LPs than the
#: epsilon's 4: a support LP costs more than a hull update).
MARGIN_BATCH = 2
#: Two support points closer than this, relative to the largest, are one point.
SAME_POINT = 1e-9
#: A halfspace row this small relative to the largest is round-off (a joint the
#: attachment does not load).
ZERO_ROW = 1e-12
#: The labels of the axes table, in the order of :data:`AXES`.
AXIS_LABELS = ("+Fx", "-Fx", "+Fy", "-Fy", "+Fz", "-Fz", "+Mx", "-Mx", "+My", "-My", "+Mz", "-Mz")
#: The unit directions (12, 6) of the axes table: forces along, then torques about,
#: each world axis, positive and negative.
AXES = np.repeat(np.eye(6), 2, axis=0) * np.tile([1.0, -1.0], 6)[:, None]
#: The directions that start a search: a regular simplex's vertices (a first hull of 4
#: facets).
SIMPLEX = simplex_directions(3)
freeze(AXES, SIMPLEX)


class WrenchStatus(enum.Enum):
    """Whether the object is held with no extra load (the origin is in W)."""

    HELD = "held"  # some forces hold it within every limit: the capacities are margins
    NOT_HELD = "not_held"  # no forces hold it even without an extra load
    SOLVER_FAILED = "solver_failed"  # the LP stopped without an answer: not decided


class SlicePart(enum.Enum):
    """Which part of the extra wrench a slice varies (the other part zero)."""

    FORCE = "force"  # [N]
    TORQUE = "torque"  # [N m]

    @property
    def columns(self) -> np.ndarray:
        """``E`` (6, 3): the wrench ``E s`` of slice coordinates ``s`` (world axes)."""
        E = np.zeros((6, 3))
        offset = 0 if self is SlicePart.FORCE else 3
        E[offset : offset + 3] = np.eye(3)
        return E

    @property
    def unit(self) -> str:
        return "N" if self is SlicePart.FORCE else "N m"


@dataclass(frozen=True)
class Support:
    """The extent ``rho(u)`` of W along M unit directions, and what binds each.

    Attributes:
        directions: the unit directions (M, 6) (world axes: force, then torque).
        value: the largest extra load along each (M,) [N or N m for a pure force or
            torque; the scale of u otherwise]; 0.0 where none is held.
        status: a :class:`CapacityStatus` each (``NONE``: not even the load 0 along u).
        binding_joints: (M, nv) bool, the joints at their limit at the extent.
        binding_contacts: (M, k) bool, the contacts at their design cone's boundary.
        joint_names, contact_names: the names of those columns.
    """

    directions: np.ndarray
    value: np.ndarray
    status: tuple[CapacityStatus, ...]
    binding_joints: np.ndarray
    binding_contacts: np.ndarray
    joint_names: tuple[str, ...]
    contact_names: tuple[str, ...]

    def __len__(self) -> int:
        return len(self.value)

    def capacity(self, i: int) -> Capacity:
        """Direction i as a :class:`Capacity` (its ``binding`` in words)."""
        return Capacity(
            self.status[i],
            float(self.value[i]),
            "extra_load",
            tuple(n for n, b in zip(self.joint_names, self.binding_joints[i]) if b),
            tuple(n for n, b in zip(self.contact_names, self.binding_contacts[i]) if b),
        )


@dataclass(frozen=True)
class Margin:
    """The radius of the largest ball of extra forces (or torques) resisted in every
    direction: the inradius of the slice of W about the origin.

    Attributes:
        part: force [N] or torque [N m].
        lower, upper: the search's bounds, ``lower <= margin <= upper`` (met within
            :data:`MARGIN_TOLERANCE` when ``status`` is CONVERGED; ``lower`` is -inf
            when the origin is not inside the slice).
        weakest: the unit direction (3,) (world axes) of ``upper``, the weakest one.
        binding: the weakest direction's extent as a :class:`Capacity` (what gives way).
        status: how the search ended (:class:`SearchStatus`), or None when an LP failed.
    """

    part: SlicePart
    lower: float
    upper: float
    weakest: np.ndarray
    binding: Capacity
    status: SearchStatus | None

    @property
    def value(self) -> float:
        """The margin: the smaller bound (they meet to the LP tolerance, which may put
        ``lower`` a rounding above ``upper``), or 0.0 when the origin is not inside."""
        return max(min(self.lower, self.upper), 0.0)

    def to_dict(self) -> dict[str, Any]:
        """The document's ``force_margin`` or ``torque_margin``."""
        return {
            "unit": self.part.unit,
            "value": self.value,
            "lower": self.lower if np.isfinite(self.lower) else None,
            "upper": self.upper if np.isfinite(self.upper) else None,
            "weakest_direction": self.weakest.tolist() if np.isfinite(self.weakest).all() else None,
            "status": "SOLVER_FAILED" if self.status is None else self.status.name,
            "binding": self.binding.binding,
        }


@dataclass(frozen=True)
class Polytope:
    """A 3-D slice of W as a polytope: V- and H-representation.

    Attributes:
        part: force [N] or torque [N m].
        vertices: its vertices (n, 3).
        triangles: the hull's triangles (t, 3), indices into ``vertices`` (for pictures).
        halfspaces: its facets (f, 4), ``[a, b]`` with ``a . s + b <= 0`` inside, ``|a| = 1``.
        volume: [N^3 or (N m)^3].
    """

    part: SlicePart
    vertices: np.ndarray
    triangles: np.ndarray
    halfspaces: np.ndarray
    volume: float

    def contains(self, points: npt.ArrayLike, tolerance: float = 1e-9) -> np.ndarray:
        """Whether each point (p, 3) is inside (within ``tolerance`` times the largest vertex)."""
        s = as_array("points", points, (None, 3))
        scale = max(1.0, float(np.abs(self.vertices).max()))
        inside = s @ self.halfspaces[:, :3].T + self.halfspaces[:, 3] <= tolerance * scale
        return np.all(inside, axis=1)


class _Undecided(Exception):
    """A slice LP failed (no optimum and no proof of infeasibility)."""


class _Empty(Exception):
    """A slice LP is infeasible: the slice is empty."""


class SliceOracle:
    """The support function of a slice of W (:class:`SlicePart`), one LP per direction,
    batched over the directions (the oracle of
    :func:`statics.analysis.quality.search.inradius_search`).

    The LP over ``x = (f, s, y)``: ``max y`` s.t. ``G f + R s = -w_ext`` (``R`` the
    slice's columns in the object's axes), ``C f = 0``, ``u . s - y = 0``, the cones,
    the normal-force floor, the joints, and ``|s_i| <= CAPACITY_CEILING``. A support
    point is known by its coordinates (points within :data:`SAME_POINT` are one).

    Args:
        design: the force problems' data at the configuration; oRw: the world axes in
            the object's (3, 3); w_ext: the object's load (6,) (object axes).
        part: the slice.

    Every LP goes to PIQP (HiGHS where PIQP cannot decide): the optima of the search's
    directions seldom recur, and certificates of kept vertices cost more than the LPs.
    """

    def __init__(
        self,
        design: steps.Design,
        oRw: np.ndarray,
        w_ext: np.ndarray,
        part: SlicePart,
    ) -> None:
        d = design
        self.design, self.part, self.m = d, part, d.m
        E = part.columns
        R = np.concatenate([oRw @ E[:3], oRw @ E[3:]])  # (6, 3), object axes
        m, p, n = d.m, len(d.C), d.m + 4
        A = np.zeros((7 + p, n))
        A[:6, :m], A[:6, m : m + 3], A[6 : 6 + p, :m] = d.G, R, d.C
        A[-1, -1] = -1.0  # the row u . s - y = 0 (u set per direction)
        G_in, h = d.joint_rows(None, 1.0)
        faces, k = G_in.shape[0], len(d.normal)
        C = np.zeros((faces + k + 6, n))
        C[:faces, :m] = G_in
        C[faces + np.arange(k), d.normal] = -1.0
        C[faces + k :, m : m + 3] = np.vstack([np.eye(3), -np.eye(3)])
        rhs = np.concatenate([h, np.full(k, -d.f_min), np.full(6, CAPACITY_CEILING)])
        b = np.concatenate([-w_ext, np.zeros(p + 1)])
        self._A, self._b, self._C, self._d = A, b, C, rhs
        self._c = np.zeros(n)
        self._c[-1] = -1.0
        self._known: dict[bytes, tuple[float, np.ndarray]] = {}
        self.points = np.zeros((0, 3))

    def _lps(self, directions: np.ndarray) -> LpBatch:
        N = len(directions)
        A = np.repeat(self._A[None], N, axis=0)
        A[:, -1, self.m : self.m + 3] = directions
        C = np.broadcast_to(self._C, (N, *self._C.shape))
        return LpBatch(self._c, A, np.tile(self._b, (N, 1)), C, np.tile(self._d, (N, 1)))

    def solve(self, directions: np.ndarray) -> np.ndarray:
        """The optima ``x = (f, s, y)`` (q, m + 4) along the unit ``directions`` (q, 3).

        Raises:
            _Empty: an LP is infeasible; _Undecided: an LP failed.
        """
        lps = self._lps(directions)
        d = self.design
        statuses, X = solve_capacity(lps, None) if not d.cones else solve_conic(d, lps)
        if CapacityStatus.SOLVER_FAILED in statuses:
            raise _Undecided
        if CapacityStatus.NONE in statuses:
            raise _Empty
        return X

    def support(self, directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``h(u)`` (q,) and the support points (q, 3) as their own keys; a direction
        asked again (a facet kept from one hull to the next) is not solved again."""
        keys = [u.tobytes() for u in directions]
        new = [i for i, key in enumerate(keys) if key not in self._known]
        if new:
            X = self.solve(directions[new])
            for i, x in zip(new, X):
                self._known[keys[i]] = (float(x[-1]), x[self.m : self.m + 3])
        heights = np.array([self._known[key][0] for key in keys])
        return heights, np.array([self._known[key][1] for key in keys]).reshape(-1, 3)

    def new_points(self, keys: np.ndarray) -> np.ndarray:
        """The points ``keys`` (q, 3) not within :data:`SAME_POINT` of one returned before."""
        fresh: list[np.ndarray] = []
        for point in keys:
            found = np.vstack([self.points, *fresh]) if fresh else self.points
            scale = SAME_POINT * max(1.0, float(np.abs(found).max(initial=0.0)))
            if not len(found) or np.abs(found - point).max(axis=1).min() > scale:
                fresh.append(point[None])
        if fresh:
            self.points = np.vstack([self.points, *fresh])
        return np.vstack(fresh) if fresh else np.zeros((0, 3))


@dataclass(frozen=True, eq=False)
class WrenchCapacity:
    """The extra wrenches a robot resists holding an object at q (the module).

    Attributes:
        status: :class:`WrenchStatus`, from ``utilisation``.
        utilisation: the least largest joint utilisation ``u* = min max_j |tau_j| /
            limit_j`` that holds the object with no extra load (the torque-aware
            optimum; the object is held when ``u* <= 1``); inf when the cones alone
            cannot hold it.
        axes: the extents along :data:`AXES` (the forces along, and the torques about,
            each world axis), labelled by :data:`AXIS_LABELS`.
        force_margin, torque_margin: :class:`Margin`.
        robot, q, joint_names, held, options: the inputs.
        timings: wall time of each step [s].
    """

    status: WrenchStatus
    utilisation: float
    axes: Support
    force_margin: Margin
    torque_margin: Margin
    robot: str
    q: np.ndarray
    joint_names: tuple[str, ...]
    held: HeldObject
    options: BudgetOptions
    timings: dict[str, float]
    setup: steps.Setup = dataclasses.field(repr=False)

    def support(self, directions: npt.ArrayLike) -> Support:
        """The extents ``rho(u)`` along unit ``directions`` (M, 6) (world axes; each row
        is normalised), with what binds each: one LP each (module docstring).

        Raises:
            ShapeError, NonFiniteError: not (M, 6) finite numbers; InvalidValueError: a
                zero row.
        """
        return extents(self.setup, _unit_rows("directions", directions, 6), self.joint_names)

    def force_polytope(self) -> Polytope:
        """The extra forces resisted with no extra torque, as a polytope [N]."""
        return slice_polytope(self.setup, SlicePart.FORCE)

    def torque_polytope(self) -> Polytope:
        """The extra torques resisted with no extra force, as a polytope [N m]."""
        return slice_polytope(self.setup, SlicePart.TORQUE)

    def to_dict(self) -> dict[str, Any]:
        """A JSON document (schema :data:`CAPACITY_SCHEMA`, ``docs/capacity-json.md``)."""
        return {
            "schema": CAPACITY_SCHEMA,
            "inputs": inputs_document(self.robot, self.q, self.held, self.options),
            "status": self.status.name,
            "utilisation": self.utilisation if np.isfinite(self.utilisation) else None,
            "axes": [
                {
                    "direction": label,
                    "unit": "N" if i < 6 else "N m",
                    **self.axes.capacity(i).to_dict(),
                    "binding": self.axes.capacity(i).binding,
                }
                for i, label in enumerate(AXIS_LABELS)
            ],
            "force_margin": self.force_margin.to_dict(),
            "torque_margin": self.torque_margin.to_dict(),
            "timings_s": dict(self.timings),
        }


def _unit_rows(name: str, directions: npt.ArrayLike, d: int) -> np.ndarray:
    """``directions`` (M, d) each scaled to unit length."""
    U = as_array(name, directions, (None, d))
    norms = np.linalg.norm(U, axis=1)
    if np.any(norms == 0.0):
        raise InvalidValueError(name, U, f"non-zero directions (M, {d})")
    return U / norms[:, None]


def extents(setup: steps.Setup, directions: np.ndarray, joint_names: Sequence[str]) -> Support:
    """The extents along unit world ``directions`` (M, 6) at one configuration."""
    d, M = setup.design, len(directions)
    directions_o = np.hstack([directions[:, :3] @ setup.oRw.T, directions[:, 3:] @ setup.oRw.T])
    found = capacities(
        d,
        np.broadcast_to(d.T, (M, *d.T.shape)),
        np.broadcast_to(d.g, (M, len(d.g))),
        directions_o,
        np.broadcast_to(setup.loads.w_ext, (M, 6)),
        None,
    )
    names = tuple(c.name or f"contact {i}" for i, c in enumerate(setup.grasp.contacts))
    value = read_only(found.value)
    return Support(
        read_only(directions),
        value,
        tuple(found.status),
        read_only(found.binding_joints),
        read_only(found.binding_contacts),
        tuple(joint_names),
        names,
    )


def slice_margin(
    oracle: SliceOracle, start: np.ndarray = SIMPLEX
) -> InradiusSearch | SearchStatus | None:
    """The search for the inradius of the oracle's slice, from the support points along
    the unit directions ``start`` (q, 3); NOT_INTERIOR for an empty slice, None when an
    LP failed."""
    tolerance = EXACT_MARGIN_TOLERANCE if oracle.design.cones else MARGIN_TOLERANCE
    try:
        points = oracle.new_points(oracle.support(start)[1])
        return inradius_search(oracle, points, batch=MARGIN_BATCH, tolerance=tolerance)
    except _Empty:
        return SearchStatus.NOT_INTERIOR
    except _Undecided:
        return None


def margin(setup: steps.Setup, part: SlicePart, joint_names: Sequence[str]) -> Margin:
    """The inradius of the ``part`` slice of W about the origin (:class:`Margin`)."""
    found = slice_margin(SliceOracle(setup.design, setup.oRw, setup.loads.w_ext, part))
    if not isinstance(found, InradiusSearch):
        weakest = np.full(3, np.nan)
        freeze(weakest)
        none = CapacityStatus.SOLVER_FAILED if found is None else CapacityStatus.NONE
        return Margin(
            part, -np.inf, -np.inf, weakest, Capacity(none, 0.0, "extra_load", (), ()), found
        )
    binding = extents(setup, (part.columns @ found.weakest)[None], joint_names).capacity(0)
    return Margin(part, found.lower, found.upper, found.weakest, binding, found.status)


def margin_value(
    design: steps.Design, oRw: np.ndarray, w_ext: np.ndarray, part: SlicePart
) -> float:
    """The margin [N or N m] of the ``part`` slice at one configuration (a sweep's): the
    smaller bound, 0.0 when the origin is not inside the slice, NaN when an LP failed."""
    found = slice_margin(SliceOracle(design, oRw, w_ext, part))
    if found is None:
        return np.nan
    if not isinstance(found, InradiusSearch):
        return 0.0
    return max(min(found.lower, found.upper), 0.0)


def slice_polytope(setup: steps.Setup, part: SlicePart) -> Polytope:
    """The ``part`` slice of W as a polytope. Where the forces are fixed by the wrench
    (one rigid attachment: ``G`` square and invertible, no internal forces) every
    constraint is linear in ``s`` and the slice is the intersection of those halfspaces
    (qhull); otherwise its vertices are found by support LPs
    (:func:`statics.analysis.quality.search.hull_search`). A slice with no interior
    (empty or flat) has no vertices and volume 0.

    Raises:
        SolverError: a support LP failed.
    """
    d = setup.design
    determined = d.G.shape == (6, 6) and not d.cones and len(d.C) == 0
    if determined and np.linalg.matrix_rank(d.G) == 6:
        points = _halfspace_vertices(*_determined_halfspaces(setup, part))
    else:
        oracle = SliceOracle(setup.design, setup.oRw, setup.loads.w_ext, part)
        try:
            start = oracle.new_points(
                oracle.support(np.vstack([AXES[:6, :3], simplex_directions(3)]))[1]
            )
            points = hull_search(oracle, start, tolerance=MARGIN_TOLERANCE)
        except _Empty:
            points = np.zeros((0, 3))
        except _Undecided:
            what = f"the support LPs of the {part.value} slice"
            raise SolverError(what, "SOLVER_FAILED", "an LP stopped without an answer") from None
    return _polytope(part, points)


def _determined_halfspaces(setup: steps.Setup, part: SlicePart) -> tuple[np.ndarray, np.ndarray]:
    """``A s <= b`` of the slice where ``f = -G^-1 (w_ext + R s)``: the cone rows, the
    normal-force floor, the joints and the ceiling box."""
    d = setup.design
    E = part.columns
    R = np.concatenate([setup.oRw @ E[:3], setup.oRw @ E[3:]])
    G_inv = np.linalg.inv(d.G)
    f0, F = -G_inv @ setup.loads.w_ext, -G_inv @ R  # f = f0 + F s
    G_in, h = d.joint_rows(None, 1.0)
    floor = np.zeros((len(d.normal), d.m))
    floor[np.arange(len(d.normal)), d.normal] = -1.0
    rows = np.vstack([G_in, floor])
    rhs = np.concatenate([h, np.full(len(d.normal), -d.f_min)])
    box = np.vstack([np.eye(3), -np.eye(3)])
    A = np.vstack([rows @ F, box])
    b = np.concatenate([rhs - rows @ f0, np.full(6, CAPACITY_CEILING)])
    return A, b


def _halfspace_vertices(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The vertices of ``{s : A s <= b}`` (bounded), or none when it has no interior:
    the halfspaces' intersection about the Chebyshev centre (an LP)."""
    norms = np.linalg.norm(A, axis=1)
    kept = norms > ZERO_ROW * norms.max()  # a row of round-off bounds nothing
    if np.any(b[~kept] < 0.0):
        return np.zeros((0, A.shape[1]))
    A, b, norms = A[kept] / norms[kept, None], b[kept] / norms[kept], np.ones(kept.sum())
    n = A.shape[1]
    c = np.zeros(n + 1)
    c[-1] = -1.0  # max t: the ball of radius t about the centre inside every halfspace
    lower, upper = np.r_[np.full(n, -np.inf), 0.0], np.full(n + 1, np.inf)
    program = QuadraticProgram(
        np.zeros((n + 1, n + 1)), c, None, None, np.hstack([A, norms[:, None]]), b, lower, upper
    )
    centre = solve_lp(program, "Chebyshev centre")
    if centre.status is not SolverStatus.OPTIMAL:
        return np.zeros((0, n))
    if centre.x[-1] <= SAME_POINT * max(1.0, float(np.abs(centre.x[:n]).max())):
        return np.zeros((0, n))
    try:
        found = HalfspaceIntersection(np.hstack([A, -b[:, None]]), centre.x[:n])
    except QhullError:
        return np.zeros((0, n))
    return found.intersections


def _polytope(part: SlicePart, points: np.ndarray) -> Polytope:
    """The :class:`Polytope` of the hull of ``points`` (p, 3)."""
    try:
        hull = ConvexHull(points) if len(points) > 3 else None
    except QhullError:
        hull = None
    if hull is None:
        nothing = np.zeros((0, 3)), np.zeros((0, 3), int), np.zeros((0, 4))
        for array in nothing:
            freeze(array)
        return Polytope(part, *nothing, 0.0)
    index = np.full(len(points), -1)
    index[hull.vertices] = np.arange(len(hull.vertices))
    vertices, triangles = points[hull.vertices], index[hull.simplices]
    scale = SAME_POINT * max(1.0, float(np.abs(vertices).max()))
    halfspaces = np.zeros((0, 4))
    for plane in hull.equations:  # a facet of several triangles is one halfspace
        if not len(halfspaces) or np.abs(halfspaces - plane).max(axis=1).min() > scale:
            halfspaces = np.vstack([halfspaces, plane])
    freeze(vertices, triangles, halfspaces)
    return Polytope(part, vertices, triangles, halfspaces, float(hull.volume))


def wrench_capacity(
    robot: Robot,
    q: npt.ArrayLike,
    held: HeldObject | None = None,
    options: BudgetOptions | None = None,
    **overrides: Any,
) -> WrenchCapacity:
    """The extra wrenches the robot resists holding an object at q (module docstring):
    the extents along the world axes, and the force and torque margins.

    Args:
        robot, q, held, options, overrides: as :func:`statics.torque_budget` takes them
            (the same steps up to the force problems; ``capacity_direction`` and the
            objective play no part).

    Raises:
        UnknownNameError, InvalidValueError, ShapeError, NonFiniteError: as the budget.
    """
    clock = steps.Clock()
    options = BudgetOptions.of(options, **overrides)
    at = steps.setup(robot, q, held, options, clock)
    names = velocity_names(robot.model)
    solution = utilisation_lp(at.design, at.loads.w_ext)
    if solution.status is SolverStatus.INFEASIBLE:
        status, utilisation = WrenchStatus.NOT_HELD, np.inf
    elif not solution:
        status, utilisation = WrenchStatus.SOLVER_FAILED, np.nan
    else:
        utilisation = float(solution.x[-1])
        held_ = utilisation <= 1.0 + steps.BINDING_TOLERANCE
        status = WrenchStatus.HELD if held_ else WrenchStatus.NOT_HELD
    clock.lap("utilisation")
    axes = extents(at, AXES, names)
    clock.lap("axes")
    force, torque = (margin(at, part, names) for part in SlicePart)
    clock.lap("margins")
    return WrenchCapacity(
        status=status,
        utilisation=utilisation,
        axes=axes,
        force_margin=force,
        torque_margin=torque,
        robot=robot.name,
        q=at.inputs.q,
        joint_names=names,
        held=at.held,
        options=options,
        timings=clock.total(),
        setup=at,
    )


def force_polytope(
    robot: Robot,
    q: npt.ArrayLike,
    held: HeldObject | None = None,
    options: BudgetOptions | None = None,
    **overrides: Any,
) -> Polytope:
    """The extra forces [N] (world axes, at the object's centre, no extra torque) that
    the robot resists holding an object at q: ``wrench_capacity(...).force_polytope()``
    without the extents and margins. With a rigid attachment (``model="rigid"``), minus
    the arm's force polytope with gravity as its bias (module docstring).

    Raises:
        UnknownNameError, InvalidValueError, ShapeError, NonFiniteError: as the budget;
        SolverError: a support LP failed.
    """
    options = BudgetOptions.of(options, **overrides)
    return slice_polytope(steps.setup(robot, q, held, options, steps.Clock()), SlicePart.FORCE)
