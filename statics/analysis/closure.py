"""Force closure, form closure and strictly internal forces (Murray, Li, Sastry 1994, ch. 5).

A grasp is in *force closure* when its contact forces in the friction cones
produce every object wrench, ``G(FC) = R^6``. With the polyhedral cones
``f = F a``, ``a >= 0``, the reachable wrenches are the non-negative
combinations of the primitive wrenches ``W = G F`` (6 x g), and

    cone(W) = R^6  <=>  rank W = 6  and  W a = 0 for some a > 0 (elementwise).

The rank test alone misses one-sided sets; the positive null vector alone
wrongly accepts rank-deficient ones (two antipodal hard fingers: rank 5).
Both are decided on wrenches made commensurate first: :func:`force_closure`
divides the torques by the grasp's characteristic length L (the one
:func:`statics.analysis.quality.ferrari_canny` uses, so that both take the
rank of the same matrix by the same rule and agree on every grasp), and
:func:`wrench_closure` scales the force rows and the torque rows of the
wrenches it is given to a largest entry of 1. The rank rule is relative
(:mod:`statics.model.rank`), so the verdict does not change with the unit of
length, a scaling of all wrenches, or the object frame.
The second condition is decided by one linear program (scipy's HiGHS,
dual simplex):

    t* = max t   s.t.   W a = 0,   a >= t 1,   sum(a) <= 1,

and the *closure margin* is ``g t*`` in [0, 1]: the largest ratio
``min(a) / mean(a)`` of a non-negative combination of the primitive wrenches
that balances. It is unchanged by any change of object frame or units
(``W -> A W`` with A invertible leaves ``{a : W a = 0}`` as it is), 1 for a
perfectly balanced set, and 0 on the boundary of force closure.

A *strictly internal force* is an ``f`` with ``G f = 0`` and every ``f_i``
inside its cone: force closure <=> rank G = 6 and a strictly internal force exists.
*Form closure* is force closure with frictionless contacts only (the
primitive wrenches are the columns of G; it needs at least 7 contacts).
For two soft fingers MLS Theorem 5.7 gives a geometric test,
:func:`two_soft_finger_closure`: the line through the contacts inside both
cones, the fingers squeezing towards each other or spreading apart.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from statics.analysis.quality import characteristic_length
from statics.exceptions import InvalidValueError
from statics.model.cones import DEFAULT_EDGES, ConeApproximation, cone_margin
from statics.model.contacts import Contact, ContactModel
from statics.model.grasp import Grasp
from statics.model.spatial import scale_torques
from statics.solvers import ClarabelProblem, QuadraticProgram, highs_lp, numerical_rank
from statics.validation import as_array, freeze

#: Smallest LP optimum counted as strictly positive (closure margin, internal-force margin).
CLOSURE_TOLERANCE = 1e-9
#: How force closure with the exact cones is decided.
EXACT_METHOD = "rank G = 6 and a strictly internal force in the exact cones (Clarabel)"

#: The method every closure result reports.
CLOSURE_METHOD = "rank (SVD) + linear program (scipy HiGHS dual simplex)"


class ClosureStatus(enum.Enum):
    """Verdict of a closure test."""

    FORCE_CLOSURE = "force closure"
    NOT_FORCE_CLOSURE = "rank 6, but no strictly positive combination of the wrenches balances"
    RANK_DEFICIENT = "the wrenches span fewer than 6 dimensions"


@dataclass(frozen=True)
class ClosureResult:
    """Outcome of :func:`force_closure`, :func:`form_closure` or :func:`wrench_closure`.

    ``bool(result)`` is the verdict.

    Attributes:
        status: the verdict, with the reason when negative.
        margin: closure margin ``g t*`` in [0, 1] (module docstring); 0.0 unless rank 6.
        rank: rank of the primitive wrenches ``W`` (equal to rank G).
        wrenches: g, the number of primitive wrenches.
        method: how it was decided.
        edges: polygon edges of the friction cones (None: frictionless, form closure).
        approximation: cone approximation used (None: frictionless, form closure).
        length: characteristic length L [m] the torques were divided by (None:
            :func:`wrench_closure`, which scales force and torque rows to 1).
    """

    status: ClosureStatus
    margin: float
    rank: int
    wrenches: int
    method: str = CLOSURE_METHOD
    edges: int | None = None
    approximation: ConeApproximation | None = None
    length: float | None = None

    def __bool__(self) -> bool:
        return self.status is ClosureStatus.FORCE_CLOSURE


@dataclass(frozen=True, eq=False)
class InternalForceResult:
    """Outcome of :func:`strictly_internal_force`; ``bool(result)`` is ``exists``.

    Attributes:
        exists: whether a force with ``G f = 0`` lies strictly inside every cone.
        force: the force ``f`` (m,) of largest margin with every normal force <= 1 N.
        margin: its smallest cone margin [N] (normal-force slack, see
            :mod:`statics.model.cones`), in [0, 1]; 0 when none exists.
        cone_margins: each contact's margin of ``force`` (k,) [N] in the cones used.
        residual: ``max|G f|`` [N, N m], the program's equilibrium error.
        edges, approximation: the cones used (edges None for the exact cones).
    """

    exists: bool
    force: np.ndarray
    margin: float
    cone_margins: np.ndarray
    residual: float
    edges: int | None
    approximation: ConeApproximation

    def __bool__(self) -> bool:
        return self.exists


class TwoFingerSense(enum.Enum):
    """How two soft fingers balance along the line through their contacts."""

    SQUEEZE = "squeeze"  # each finger pushes towards the other contact
    SPREAD = "spread"  # each finger pushes away from the other (inside a ring or a cup)


@dataclass(frozen=True, eq=False)
class TwoFingerClosure:
    """Outcome of :func:`two_soft_finger_closure`; ``bool(result)`` is ``closure``.

    Attributes:
        closure: the line between the contacts lies strictly inside both exact cones.
        sense: the sense that holds; None when neither does.
        angles: angle [rad] at each contact between its inward normal and the
            line's direction in the sense of larger margin (``sense``, or the
            nearer sense when neither holds) (2,): towards the other contact
            for SQUEEZE, away from it for SPREAD.
        half_angles: friction-cone half-angles ``atan(mu_i)`` [rad] (2,).
        margin: ``min(half_angles - angles)`` [rad]; > 0 exactly when ``closure``.
        squeeze_margin, spread_margin: that margin [rad] for each sense.
    """

    closure: bool
    sense: TwoFingerSense | None
    angles: np.ndarray
    half_angles: np.ndarray
    margin: float
    squeeze_margin: float
    spread_margin: float

    def __bool__(self) -> bool:
        return self.closure


def _check_grasp(grasp: object) -> Grasp:
    if not isinstance(grasp, Grasp):
        raise InvalidValueError("grasp", grasp, "a statics.Grasp")
    return grasp


def _closure_margin(W: np.ndarray) -> float:
    """``g t*`` of the module docstring, with ``a = b + t 1``, ``b >= 0``."""
    g = W.shape[1]
    c = np.zeros(g + 1)
    c[-1] = -1.0
    A_eq = np.hstack([W, W.sum(axis=1, keepdims=True)])
    A_ub = np.append(np.ones(g), float(g))[None]
    bounds = [(0.0, None)] * g + [(None, None)]
    lp = highs_lp(c, A_ub=A_ub, b_ub=[1.0], A_eq=A_eq, b_eq=np.zeros(6), bounds=bounds)
    return float(g * lp.require("closure margin")[-1])


def _verdict(
    W: np.ndarray,
    edges: int | None,
    approximation: ConeApproximation | None,
    length: float | None,
) -> ClosureResult:
    """Closure of commensurate wrenches W (6 x g): relative rank, then the margin LP."""
    largest = float(np.abs(W).max()) if W.size else 0.0
    if largest > 0.0:
        W = W / largest  # the LP's feasible set is unchanged; its numbers are O(1)
    rank, margin = numerical_rank(W), 0.0
    if rank < 6:
        status = ClosureStatus.RANK_DEFICIENT
    else:
        margin = _closure_margin(W)
        status = ClosureStatus.FORCE_CLOSURE
        if margin <= CLOSURE_TOLERANCE:
            status, margin = ClosureStatus.NOT_FORCE_CLOSURE, 0.0
    return ClosureResult(
        status, margin, rank, W.shape[1], CLOSURE_METHOD, edges, approximation, length
    )


def wrench_closure(
    wrenches: npt.ArrayLike,
    edges: int | None = None,
    approximation: ConeApproximation | None = None,
) -> ClosureResult:
    """Whether the non-negative combinations of the columns of ``wrenches`` (6 x g) are R^6.

    The force rows and the torque rows are each scaled to a largest entry of 1
    (an invertible change of coordinates, which leaves the verdict and the margin
    as they are, and makes the rank independent of units).
    ``edges`` and ``approximation`` are only recorded in the result.
    """
    W = as_array("wrenches", wrenches, (6, None))
    if W.size:
        blocks = np.abs(W).reshape(2, 3, -1).max(axis=(1, 2))
        W = W / np.repeat(np.where(blocks > 0.0, blocks, 1.0), 3)[:, None]
    return _verdict(W, edges, approximation, None)


def force_closure(
    grasp: Grasp,
    edges: int = DEFAULT_EDGES,
    approximation: ConeApproximation | str = ConeApproximation.INNER,
    length: float | None = None,
) -> ClosureResult:
    """Whether the grasp's polyhedral cones produce every object wrench, ``G(FC) = R^6``.

    The torques of the primitive wrenches are divided by the characteristic
    length L (``length``, default the largest contact distance from the object
    origin, as in :func:`statics.analysis.quality.ferrari_canny`).

    The inner approximation (default) is conservative: a grasp in force closure
    with it is in force closure with the exact cones. The outer one is
    optimistic: a grasp not in force closure with it is not with the exact cones.
    ``approximation="exact"`` decides it with the exact cones: rank G = 6 (torques
    over L) and a strictly internal force (:func:`strictly_internal_force`, a
    second-order-cone program); the margin is then that force's ``s*`` [N], the
    smallest normal-force slack of the deepest internal force whose normal forces are
    at most 1 N (there are no primitive wrenches: ``wrenches`` is 0).

    Raises:
        InvalidValueError: ``grasp`` is not a Grasp, or ``edges`` is not an integer >= 3.
        UnknownNameError: unknown ``approximation``.
    """
    approximation = ConeApproximation.parse(approximation)
    grasp = _check_grasp(grasp)
    L = characteristic_length(grasp, length)
    if not approximation.polyhedral:
        return _exact_verdict(grasp, L)
    W = scale_torques(grasp.primitive_wrenches(edges, approximation), L)
    return _verdict(W, edges, approximation, L)


def _exact_verdict(grasp: Grasp, L: float) -> ClosureResult:
    """Force closure with the exact cones (:func:`force_closure`)."""
    rank = numerical_rank(scale_torques(grasp.grasp_map(), L))
    status, margin = ClosureStatus.RANK_DEFICIENT, 0.0
    if rank == 6:
        internal = strictly_internal_force(grasp, approximation=ConeApproximation.EXACT)
        status = ClosureStatus.FORCE_CLOSURE if internal else ClosureStatus.NOT_FORCE_CLOSURE
        margin = internal.margin
    return ClosureResult(status, margin, rank, 0, EXACT_METHOD, None, ConeApproximation.EXACT, L)


def form_closure(grasp: Grasp) -> ClosureResult:
    """Force closure of a grasp whose contacts are all frictionless (W = G).

    A frictionless grasp needs at least 7 contacts in 3-D: with 6 or fewer, G
    (6 x k) has no null vector with all entries positive.

    Raises:
        InvalidValueError: not a Grasp, or a contact that is not frictionless.
    """
    grasp = _check_grasp(grasp)
    models = [c.model.value for c in grasp.contacts]
    if any(c.model is not ContactModel.FRICTIONLESS for c in grasp.contacts):
        raise InvalidValueError(
            "contact models", models, "all 'frictionless' for form closure; use force_closure"
        )
    L = characteristic_length(grasp)
    return _verdict(scale_torques(grasp.grasp_map(), L), None, None, L)


def strictly_internal_force(
    grasp: Grasp,
    edges: int = DEFAULT_EDGES,
    approximation: ConeApproximation | str = ConeApproximation.INNER,
) -> InternalForceResult:
    """The internal force (``G f = 0``) deepest inside the polyhedral cones.

    Solves ``max s  s.t.  G f = 0,  H f + s <= 0 (every face),  f_z,i <= 1 N``
    with HiGHS: ``s*`` [N] is the largest smallest normal-force slack of an
    internal force whose normal forces are at most 1 N. One exists iff
    ``s* > 0``. The internal-force subspace is :meth:`Grasp.internal_force_basis`.
    """
    approximation = ConeApproximation.parse(approximation)
    grasp = _check_grasp(grasp)
    if not approximation.polyhedral:
        return _exact_internal_force(grasp)
    G, H = grasp.grasp_map(), grasp.face_matrix(edges, approximation)
    m = grasp.dim
    c = np.zeros(m + 1)
    c[-1] = -1.0
    bounds: list[tuple[float | None, float | None]] = [(None, None)] * (m + 1)
    for s, contact in zip(grasp.slices, grasp.contacts):
        bounds[s.start + contact.model.normal_index] = (None, 1.0)  # f_z,i <= 1 N
    lp = highs_lp(
        c,
        A_ub=np.hstack([H, np.ones((H.shape[0], 1))]),
        b_ub=np.zeros(H.shape[0]),
        A_eq=np.hstack([G, np.zeros((6, 1))]),
        b_eq=np.zeros(6),
        bounds=bounds,
    )
    force = np.array(lp.require("strictly internal force")[:m])
    cones = grasp.cones(edges, approximation)
    cone_margins = np.array([cone.margin(force[s]) for s, cone in zip(grasp.slices, cones)])
    margin = float(cone_margins.min())
    exists = margin > CLOSURE_TOLERANCE
    force.flags.writeable = False
    cone_margins.flags.writeable = False
    return InternalForceResult(
        exists,
        force,
        margin if exists else 0.0,
        cone_margins,
        float(np.abs(G @ force).max()),
        edges,
        approximation,
    )


def _exact_internal_force(grasp: Grasp) -> InternalForceResult:
    """:func:`strictly_internal_force` with the exact cones: ``max s`` s.t. ``G f = 0``,
    every ``f_i - s e_z`` in its exact cone, ``f_z,i <= 1 N`` (a second-order-cone
    program, Clarabel)."""
    G, m = grasp.grasp_map(), grasp.dim
    nonneg, second_order = grasp.exact_cones()
    e_n = np.zeros(m)
    normal = [s.start + c.model.normal_index for s, c in zip(grasp.slices, grasp.contacts)]
    e_n[normal] = 1.0
    upper = np.full(m + 1, np.inf)
    upper[normal] = 1.0
    program = QuadraticProgram(
        np.zeros((m + 1, m + 1)),
        np.r_[np.zeros(m), -1.0],
        np.hstack([G, np.zeros((6, 1))]),
        np.zeros(6),
        np.hstack([-nonneg, (nonneg @ e_n)[:, None]]),
        np.zeros(len(nonneg)),
        np.full(m + 1, -np.inf),
        upper,
    )
    blocks = [np.hstack([M, -(M @ e_n)[:, None]]) for M in second_order]
    solution = ClarabelProblem(program, blocks, name="strictly internal force").solve()
    force = np.array(solution.x[:m]) if solution else np.zeros(m)
    solution.require("strictly internal force")
    cone_margins = np.array(
        [
            cone_margin(force[s], c.model, c.mu, c.gamma)
            for s, c in zip(grasp.slices, grasp.contacts)
        ]
    )
    margin = float(cone_margins.min())
    exists = margin > CLOSURE_TOLERANCE
    freeze(force, cone_margins)
    residual = float(np.abs(G @ force).max())
    return InternalForceResult(
        exists,
        force,
        margin if exists else 0.0,
        cone_margins,
        residual,
        None,
        ConeApproximation.EXACT,
    )


def two_soft_finger_closure(c1: Contact, c2: Contact) -> TwoFingerClosure:
    """MLS Theorem 5.7: two soft fingers and the line through their contacts.

    The line must lie inside both exact friction cones, in either sense: at
    each contact the angle between the inward normal ``n_i`` and the
    direction to the other contact is below ``atan(mu_i)`` (SQUEEZE), or the
    angle between ``n_i`` and the direction away from it is (SPREAD: the
    fingers push apart from inside the object). Equal and opposite normal
    forces along the line then balance. Normals that point the same way
    along the line are never in closure (their angles sum to pi in both senses).

    Exact as ``gamma / |p1 - p2| -> 0`` and sufficient for any ``gamma > 0``:
    with torsion some grasps whose line lies just outside a cone are in force
    closure too, since torsion lets the balancing forces tilt (the LP of
    :func:`force_closure` finds them).

    Raises:
        InvalidValueError: not two soft-finger contacts (``soft`` or
            ``soft_elliptic``, whose sections at ``m_z = 0`` are both the cone
            of ``mu``; two point contacts are never in force closure: rank
            G <= 5), or coincident contact points.
    """
    for name, contact in (("c1", c1), ("c2", c2)):
        if not isinstance(contact, Contact) or not contact.model.has_torsion:
            raise InvalidValueError(
                name,
                getattr(contact, "model", contact),
                "a soft-finger Contact; the theorem is for two soft fingers "
                "(use force_closure for other models)",
            )
    line = c2.point - c1.point
    length = float(np.linalg.norm(line))
    if length == 0.0:
        raise InvalidValueError("c2.point", c2.point, "a point distinct from c1.point")
    towards_other = np.stack([line, -line]) / length
    normals = np.stack([c1.normal, c2.normal])
    cos = np.sum(normals * towards_other, axis=1)
    sin = np.linalg.norm(np.cross(normals, towards_other), axis=1)
    squeeze_angles = np.arctan2(sin, cos)
    spread_angles = np.pi - squeeze_angles
    half_angles = np.arctan(np.array([c1.mu, c2.mu]))
    squeeze_margin = float(np.min(half_angles - squeeze_angles))
    spread_margin = float(np.min(half_angles - spread_angles))
    if squeeze_margin >= spread_margin:
        nearer, angles, margin = TwoFingerSense.SQUEEZE, squeeze_angles, squeeze_margin
    else:
        nearer, angles, margin = TwoFingerSense.SPREAD, spread_angles, spread_margin
    angles.flags.writeable = half_angles.flags.writeable = False
    closure = margin > 0.0
    return TwoFingerClosure(
        closure,
        nearer if closure else None,
        angles,
        half_angles,
        margin,
        squeeze_margin,
        spread_margin,
    )
