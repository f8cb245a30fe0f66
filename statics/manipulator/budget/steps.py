"""The torque budget's steps, each a function of plain values (the sweep runs them too).

For contacts fixed on finger links (frame ``f``, contact frame ``c`` placed at
``fMc``) and an object at ``wMo`` (origin at its centre of mass), the budget is
(Murray, Li and Sastry 1994, ch. 5, for the grasp statics):

1. :func:`check_inputs`: the robot, q, the object and the options, checked once;
2. :func:`place`: the object placed from the fingertips when none is given;
3. :func:`kinematics`: forward kinematics gives ``wMc = wMf fMc``, the torque map
   ``T = [J_c1^T B_1 ... J_ck^T B_k]`` (LOCAL contact-frame Jacobians,
   :class:`statics.manipulator.torques.ContactFrames`), the gravity torques ``g(q)``
   and the pose of the hand joint, in the thread's own ``pin.Data``;
4. :func:`design_grasp`: ``oMc = wMo^-1 wMc`` with the *design* friction ``mu / S``,
   ``gamma / S``, and :func:`loads`: gravity plus the task load,
   ``w_ext = [oRw (m g_w + f_task_w); oRw tau_task_w]``; :func:`design`: the data of
   the force problems (grasp map, cone faces, ``T``, ``g``, limits);
5. :func:`forces` (:mod:`.objectives`): ``f`` with ``G f = -w_ext`` in the design cones,
   chosen by the objective;
6. torques ``tau = g(q) + T f`` and :func:`statuses`;
7. :func:`capacity` (:mod:`.capacity`): the largest load held at q, and what binds it.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from statics.analysis.forces import ForceStatus
from statics.exceptions import InvalidValueError, ShapeError
from statics.manipulator.budget.options import BudgetOptions, PassiveForces
from statics.manipulator.budget.result import BudgetStatus
from statics.manipulator.passive import PassiveInternal, passive_internal, rotational_coordinates
from statics.manipulator.torques import ContactFrames
from statics.model.cones import cone_margin
from statics.model.contacts import Contact, ContactModel
from statics.model.grasp import Grasp
from statics.scratch import thread_data
from statics.types import HeldObject, Robot
from statics.validation import as_array, check_joint_limits, check_robot, freeze, read_only

#: The source of an effort limit that the options change.
USER_LIMIT = "user override"
#: Utilisation above which a joint counts as over its limit (or binding at the capacity).
BINDING_TOLERANCE = 1e-6


@dataclass(frozen=True)
class Inputs:
    """What the budget computes from, checked: the configuration (nq,), the object
    (None until :func:`place`), the effort limits (nv,) and their sources."""

    q: np.ndarray
    held: HeldObject | None
    limits: np.ndarray
    sources: tuple[str, ...]


def check_inputs(
    robot: Robot, q: npt.ArrayLike, held: HeldObject | None, options: BudgetOptions
) -> Inputs:
    """``robot``, ``q`` (within the joint limits unless the options allow otherwise),
    ``held`` and the options' effort limits, checked once (the other steps trust them).
    A limit the options change has the source :data:`USER_LIMIT`; the others keep the
    robot's.

    Raises:
        InvalidValueError: no robot, q outside the joint limits, a bad object.
        ShapeError, NonFiniteError: a badly shaped or non-finite q or limits.
    """
    model = check_robot("robot", robot)
    q = read_only(as_array("q", q, (model.nq,)))
    if not options.allow_outside_limits:
        check_joint_limits("q", model, q)
    if held is not None:
        check_held(model, held)
    if options.effort_limits is None:
        return Inputs(q, held, read_only(robot.effort_limits), tuple(robot.limits_source))
    limits = options.effort_limits
    if limits.shape != (model.nv,):
        raise ShapeError("effort_limits", limits.shape, f"({model.nv},)")
    sources = tuple(
        source if new == old else USER_LIMIT
        for new, old, source in zip(limits, robot.effort_limits, robot.limits_source)
    )
    return Inputs(q, held, limits, sources)


def check_held(model: pin.Model, held: object) -> HeldObject:
    """``held`` if it is a :class:`HeldObject` with contacts on frames of the model."""
    if not isinstance(held, HeldObject):
        raise InvalidValueError("held", held, "a statics.HeldObject or None")
    if not held.contacts:
        raise InvalidValueError("held.contacts", held.contacts, "at least one contact")
    for c in held.contacts:
        if not 0 <= c.frame_id < model.nframes:
            raise InvalidValueError(f"frame_id of {c.name!r}", c.frame_id, "a frame of the model")
    return held


def place(robot: Robot, inputs: Inputs) -> HeldObject:
    """The object of ``inputs``, or ``robot.place_object(q)`` when none was given."""
    if inputs.held is not None:
        return inputs.held
    return check_held(robot.model, robot.place_object(inputs.q))


def contact_frames(model: pin.Model, held: HeldObject, options: BudgetOptions) -> ContactFrames:
    """The contacts' frames on the robot, with the options' contact basis."""
    contacts = held.contacts
    basis = options.model.basis
    return ContactFrames.on(
        model, [c.frame_id for c in contacts], [c.fMc for c in contacts], [basis] * len(contacts)
    )


@dataclass(frozen=True)
class Kinematics:
    """What one configuration gives: the contact frames' world poses ``wMc``, the torque
    map ``T`` (nv, m), the gravity torques ``g(q)`` (nv,) and the hand joint's pose
    ``wMh`` (:attr:`ContactFrames.hand_joint`)."""

    wMcs: tuple[pin.SE3, ...]
    T: np.ndarray
    tau_gravity: np.ndarray
    wMh: pin.SE3


def kinematics(model: pin.Model, frames: ContactFrames, q: np.ndarray) -> Kinematics:
    """Forward kinematics, ``T`` and ``g(q)`` at a checked q, in this thread's ``pin.Data``
    (:func:`statics.scratch.thread_data`); what is kept is copied out of it."""
    data = thread_data(model)
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    T = frames.torque_map(model, data)
    wMcs = frames.world_poses(data)
    wMh = pin.SE3(data.oMi[frames.hand_joint])
    tau_gravity = pin.computeGeneralizedGravity(model, data, q).copy()
    freeze(T, tau_gravity)
    return Kinematics(wMcs, T, tau_gravity, wMh)


def design_grasp(
    options: BudgetOptions, wMo: pin.SE3, names: Sequence[str], wMcs: Sequence[pin.SE3]
) -> Grasp:
    """The contacts (named ``names``) in the object frame, ``oMc = wMo^-1 wMc``, with the
    design friction ``mu / S`` and ``gamma / S``."""
    mu, gamma = options.design_mu, options.design_gamma
    return Grasp(
        [Contact(wMo.actInv(wMc), options.model, mu, gamma, name) for wMc, name in zip(wMcs, names)]
    )


def to_object(oRw: np.ndarray, w_world: np.ndarray) -> np.ndarray:
    """A wrench about the object origin from world axes to object axes (``oRw`` (3, 3), or
    (N, 3, 3) for N poses: then (N, 6))."""
    return np.concatenate((oRw @ w_world[:3], oRw @ w_world[3:]), axis=-1)


@dataclass(frozen=True)
class Loads:
    """Object-frame wrenches: gravity per kg, the task load, and their sum ``w_ext``
    ((6,) each, or (N, 6) for N poses)."""

    per_kg: np.ndarray
    task_o: np.ndarray
    w_ext: np.ndarray


def loads(options: BudgetOptions, oRw: np.ndarray, gravity_w: np.ndarray) -> Loads:
    """The loads at the object's orientation ``oRw`` (3, 3), or at each of (N, 3, 3)."""
    per_kg = np.zeros((*oRw.shape[:-2], 6))
    per_kg[..., :3] = oRw @ gravity_w  # gravity on 1 kg at the object origin, object axes
    task_o = to_object(oRw, options.task_wrench)
    return Loads(per_kg, task_o, options.object_mass * per_kg + task_o)


@dataclass(frozen=True)
class Design:
    """The force problems' data at one configuration.

    ``G`` grasp map, ``H`` design-cone rows (``H f <= 0``: the polyhedral faces, or
    the exact cones' linear rows), ``cones`` the exact cones' second-order blocks ``M_i``
    (``M_i f`` in Q; none for polyhedral cones), ``T`` torque map,
    ``g`` gravity torques, ``limits`` the effort limits, ``normal`` the indices of the
    normal forces in ``f``, ``f_min`` the least normal force [N], ``passive`` the
    grasp's passive internal forces and ``C`` (d, m) the rows of ``C f = 0`` that keep
    the forces off them (none when the options allow them).
    """

    G: np.ndarray
    H: np.ndarray
    T: np.ndarray
    g: np.ndarray
    limits: np.ndarray
    normal: np.ndarray
    f_min: float
    passive: PassiveInternal
    C: np.ndarray
    grasp: Grasp
    cones: tuple[np.ndarray, ...] = ()

    @property
    def m(self) -> int:
        """The number of force components."""
        return self.G.shape[1]

    def at(self, T: np.ndarray, g: np.ndarray) -> Design:
        """The same grasp at another configuration (its ``T`` and ``g``; the passive
        internal forces of a grasp do not change with the joints that carry every
        contact, which alone move while the grasp stays: :mod:`statics.manipulator.sweep`)."""
        return dataclasses.replace(self, T=T, g=g)

    def equalities(
        self, w_fixed: np.ndarray, y: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """``A x = b`` of equilibrium ``G f (+ y y_column) = -w_fixed`` and ``C f = 0``, over
        ``x = f`` (``y`` None) or ``x = (f, y)`` (``y`` the column (6,) of y)."""
        A = np.vstack([self.G, self.C])
        if y is not None:
            A = np.hstack([A, np.r_[y, np.zeros(len(self.C))][:, None]])
        return A, np.concatenate((-w_fixed, np.zeros(len(self.C))))

    def margins(self, f: np.ndarray) -> np.ndarray:
        """The normal-force slack [N] of each contact (N, k) in its design cone, for
        forces ``f`` (N, m): polyhedral ``-max(H_i f_i)`` (every contact with the same
        number of faces, each with -1 at ``f_n``), or exact."""
        k = len(self.grasp)
        if not self.grasp.contacts[0].model.has_cone:  # rigid attachments never slip
            return np.full((len(f), k), np.inf)
        if not self.cones:
            return -(f @ self.H.T).reshape(len(f), k, -1).max(axis=2)
        contacts = zip(self.grasp.slices, self.grasp.contacts)
        return np.stack(
            [cone_margin(f[:, s], c.model, c.mu, c.gamma) for s, c in contacts], axis=-1
        )

    def bounds(self, f_max: float = np.inf) -> tuple[np.ndarray, np.ndarray]:
        """Bounds on ``f`` (m,): ``f_min <= f_n <= f_max`` on the normal forces."""
        lower, upper = np.full(self.m, -np.inf), np.full(self.m, np.inf)
        lower[self.normal], upper[self.normal] = self.f_min, f_max
        return lower, upper

    def joint_rows(
        self, y_column: np.ndarray | None, scale: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """``[H; T; -T]`` (with a column for y unless None) and ``h``: cones,
        ``|g + T f| <= scale limits``."""
        h_rows, nv, m = self.H.shape[0], self.T.shape[0], self.m
        G_in = np.zeros((h_rows + 2 * nv, m + (y_column is not None)))
        G_in[:h_rows, :m] = self.H
        G_in[h_rows : h_rows + nv, :m] = self.T
        G_in[h_rows + nv :, :m] = -self.T
        if y_column is not None:
            G_in[:h_rows, m] = y_column[:h_rows]
            G_in[h_rows : h_rows + nv, m] = G_in[h_rows + nv :, m] = y_column[h_rows:]
        return G_in, self.joint_h(scale)

    def joint_h(self, scale: float) -> np.ndarray:
        """``h`` of :meth:`joint_rows`: ``[0; scale lim - g; scale lim + g]``."""
        slack = scale * self.limits
        return np.concatenate([np.zeros(self.H.shape[0]), slack - self.g, slack + self.g])


def design(
    grasp: Grasp, options: BudgetOptions, kin: Kinematics, limits: np.ndarray, model: pin.Model
) -> Design:
    """The force problems' data of ``grasp`` at the configuration of ``kin`` on ``model``."""
    cone = options.model.has_cone  # a rigid attachment: no normal force to bound
    normal = np.array([s.start + options.model.normal_index for s in grasp.slices if cone], int)
    passive = passive_internal(grasp, kin.T, rotational_coordinates(model))
    excluded = options.passive_internal_forces is PassiveForces.EXCLUDE
    cones: tuple[np.ndarray, ...] = ()
    if options.cone.polyhedral:
        H = grasp.face_matrix(options.edges, options.cone)
    else:
        nonneg, cones = grasp.exact_cones()
        H = -nonneg
    return Design(
        G=grasp.grasp_map(),
        H=H,
        cones=cones,
        T=kin.T,
        g=kin.tau_gravity,
        limits=limits,
        normal=normal,
        f_min=options.min_normal_force,
        passive=passive,
        C=passive.constraint if excluded else np.zeros((0, grasp.dim)),
        grasp=grasp,
    )


def statuses(
    forces: Sequence[ForceStatus], tau: np.ndarray, limits: np.ndarray
) -> list[BudgetStatus]:
    """The budgets' statuses from the forces' statuses and the joint torques ``tau``
    (N, nv) of N configurations."""
    over = np.any(np.abs(tau) > limits * (1.0 + BINDING_TOLERANCE), axis=1)
    return [
        BudgetStatus.SOLVER_FAILED
        if f in (ForceStatus.MAX_ITER, ForceStatus.NUMERICAL_ERROR)
        else BudgetStatus.SLIPS
        if f is not ForceStatus.OPTIMAL
        else BudgetStatus.OVER_LIMIT
        if o
        else BudgetStatus.OK
        for f, o in zip(forces, over)
    ]


@dataclass(frozen=True)
class Setup:
    """Steps 1 to 4 at one configuration: the checked inputs, the object, the kinematics,
    the grasp (object frame, design friction), the loads and the force problems' data;
    ``oRw`` the world axes in the object's."""

    inputs: Inputs
    held: HeldObject
    kin: Kinematics
    grasp: Grasp
    loads: Loads
    design: Design
    oRw: np.ndarray


def setup(
    robot: Robot, q: npt.ArrayLike, held: HeldObject | None, options: BudgetOptions, clock: Clock
) -> Setup:
    """Steps 1 to 4 (module docstring), each timed by ``clock``.

    Raises:
        InvalidValueError: (:func:`check_inputs`); an attached object (a rigid attachment)
            with a friction contact model.
    """
    inputs = check_inputs(robot, q, held, options)
    clock.lap("inputs")
    held = place(robot, inputs)
    if held.attached and options.model is not ContactModel.RIGID:
        raise InvalidValueError(
            "model",
            options.model.value,
            "'rigid' for an object bolted to the robot (a fingertip of kind = 'rigid')",
        )
    clock.lap("placement")
    model = robot.model
    kin = kinematics(model, contact_frames(model, held, options), inputs.q)
    clock.lap("kinematics")
    oRw = held.wMo.rotation.T
    grasp = design_grasp(options, held.wMo, [c.name for c in held.contacts], kin.wMcs)
    found = loads(options, oRw, model.gravity.linear)
    data = design(grasp, options, kin, inputs.limits, model)
    clock.lap("grasp")
    return Setup(inputs, held, kin, grasp, found, data, oRw)


class Clock:
    """Wall time of consecutive steps [s]."""

    def __init__(self) -> None:
        self.start = self.last = time.perf_counter()
        self.laps: dict[str, float] = {}

    def lap(self, name: str) -> None:
        """The time since the last lap, as ``name``."""
        now = time.perf_counter()
        self.laps[name], self.last = now - self.last, now

    def total(self) -> dict[str, float]:
        """Every lap, and the total."""
        return self.laps | {"total": time.perf_counter() - self.start}
