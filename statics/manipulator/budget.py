"""Torque budget: can this robot hold this object at q, and with what margin?

For contacts fixed on finger links (frame ``f``, contact frame ``c`` placed at
``fMc``) and an object at ``wMo`` (origin at its centre of mass), the budget
runs these steps (Murray, Li and Sastry 1994, ch. 5, for the grasp statics):

1. validate the inputs, once;
2. kinematics: forward kinematics gives ``wMc = wMf fMc``, the torque map
   ``T = [J_c1^T B_1 ... J_ck^T B_k]`` (LOCAL contact-frame Jacobians) and
   the gravity torques ``g(q)``, in the thread's own ``pin.Data`` (``thread_data``);
3. grasp: ``oMc = wMo^-1 wMc`` and the grasp map G;
4. external wrench: gravity plus the task load,
   ``w_ext = [oRw (m g_w + f_task_w); oRw tau_task_w]``;
5. forces ``f`` with ``G f = -w_ext`` (PIQP) in the *design cones* (below),
   chosen by the objective:

   - ``min_norm``: ``min ||f||^2`` (a QP), ignoring the joints;
   - ``torque_aware``: the smallest largest joint utilisation
     ``u* = min max_j |tau_j| / limit_j`` (an LP), then among the forces with
     ``|tau_j| <= (u* + TORQUE_AWARE_SLACK) limit_j`` the min-norm ones (a
     second QP), so that the answer is unique;
   - ``max_margin``: ``max t`` such that every ``f_i - t e_n`` lies in its
     design cone (``t`` [N] is the smallest normal-force slack), with
     ``|tau_j| <= limit_j`` and ``f_n <= MAX_MARGIN_NORMAL_FORCE`` (the bound
     that keeps the LP bounded where the joints do not); when no forces meet
     every limit, the limits are scaled by the torque-aware ``u*``;

6. torques ``tau = g(q) + T f``, compared with the effort limits;
7. the *capacity*: the largest object mass (or scale of a task-wrench
   direction) held at q within the design cones, the minimum normal force
   and every effort limit (an LP, the forces free), and which constraints bind;
8. the status: ``SOLVER_FAILED`` when a force solve failed, else ``SLIPS``,
   ``OVER_LIMIT`` or ``OK``.

Safety factor S on friction (gripper sizing): the forces must lie in the
cones of ``mu / S`` and ``gamma / S`` (the design cones), while the friction
use is reported against the true ``mu`` and ``gamma``, so that it is at most
``1 / S``. Gripper makers size a friction grip by ``F_grip = m g S / (mu n)``
for n fingers, with S = 2 as the usual value; :data:`DEFAULT_SAFETY_FACTOR`
is 2. S = 1 is the textbook answer, whose min-norm forces sit on the friction
boundary (and slip in simulation). ``min_normal_force`` [N] adds a squeeze:
every contact pushes at least that hard. Both apply to the capacity too.

A solver failure is never reported as a physical outcome
(:mod:`statics.solvers.result`): the forces then carry ``MAX_ITER`` or
``NUMERICAL_ERROR`` and the budget ``SOLVER_FAILED``; a failed capacity LP
is ``CapacityStatus.SOLVER_FAILED``, not "no load can be held".
"""

from __future__ import annotations

import enum
import functools
import time
import types
import weakref
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from statics.analysis.forces import (
    ContactForces,
    ContactForceSolver,
    ForceStatus,
    failure_status,
)
from statics.choices import Choice
from statics.exceptions import InvalidValueError
from statics.limits import MAX_LOAD
from statics.model.cones import (
    DEFAULT_EDGES,
    ConeApproximation,
    cone_margin,
    friction_utilisation,
)
from statics.model.contacts import Contact, ContactModel, check_friction
from statics.model.grasp import Grasp
from statics.scratch import thread_data
from statics.solvers import PiqpProblem, QuadraticProgram, Solution, SolverStatus
from statics.solvers.vertex import LpBatch, LpOptimum, VertexCache
from statics.types import HeldObject, Robot
from statics.validation import (
    PoseField,
    ValidPose,
    as_array,
    as_real,
    check_joint_limits,
    check_robot,
    frozen_dataclass,
    read_only,
)

#: Utilisation above which a joint counts as binding at the capacity.
BINDING_TOLERANCE = 1e-6
#: Largest mass [kg] (or wrench scale) the capacity LP searches up to.
CAPACITY_CEILING = 1e5
#: Default safety factor S on friction (forces in the cones of mu / S, gamma / S).
DEFAULT_SAFETY_FACTOR = 2.0
#: Utilisation added to the torque-aware LP optimum when choosing the min-norm forces among them.
TORQUE_AWARE_SLACK = 1e-7
#: Upper bound on each normal force of the max-margin forces [N].
MAX_MARGIN_NORMAL_FORCE = 1e3
#: A contact whose normal force is at most this [N] carries no load.
UNLOADED_FORCE = 1e-6
#: Forces closer than this (times max(1, |f|)) [N] count as the min-norm forces.
SAME_FORCES_TOLERANCE = 1e-6
#: Name and version of the JSON document of :meth:`TorqueBudget.to_dict`.
BUDGET_SCHEMA = "grasp-statics.budget/1"


class BudgetStatus(enum.Enum):
    """Whether the robot holds the object."""

    OK = "ok"
    OVER_LIMIT = "over_limit"  # some joint needs more than its effort limit
    SLIPS = "slips"  # no contact forces in the friction cones resist the load
    SOLVER_FAILED = "solver_failed"  # a force solve stopped without an answer: not decided


class CapacityStatus(enum.Enum):
    """Outcome of the capacity search."""

    BOUNDED = "bounded"  # a joint limit or a friction cone binds
    UNBOUNDED = "unbounded"  # nothing binds below CAPACITY_CEILING
    NONE = "none"  # even zero load cannot be held (e.g. the arm's own weight is over limit)
    SOLVER_FAILED = "solver_failed"  # the LP stopped without an answer: not decided


class BudgetObjective(Choice):
    """Which contact forces the budget uses (the force solver's choices: ``Objective``)."""

    MIN_NORM = "min_norm"  # least-squares forces, ignoring the joints
    TORQUE_AWARE = "torque_aware"  # least largest joint utilisation, then min-norm among those
    MAX_MARGIN = "max_margin"  # largest smallest normal-force slack within every effort limit


@dataclass(frozen=True)
class Capacity:
    """The largest load held at q, with the best contact forces for it.

    The forces are free (chosen for the load, as torque-aware forces are), in
    the design cones (``mu / S``, ``gamma / S``) and with every normal force at
    least ``min_normal_force``: min-norm forces may already exceed a limit
    below the capacity.

    Attributes:
        status: :class:`CapacityStatus`.
        value: largest mass [kg] (or scale of the task-wrench direction); 0.0
            for ``NONE`` and ``SOLVER_FAILED``.
        quantity: ``"mass"`` or ``"task_wrench_scale"``.
        binding_joints: joints at their effort limit at the capacity.
        binding_contacts: contacts whose friction cone (polyhedral) binds.
    """

    status: CapacityStatus
    value: float
    quantity: str
    binding_joints: tuple[str, ...]
    binding_contacts: tuple[str, ...]

    @property
    def binding(self) -> str:
        """What limits the load, in words."""
        if self.status is CapacityStatus.UNBOUNDED:
            return f"nothing below {CAPACITY_CEILING:g}"
        if self.status is CapacityStatus.NONE:
            return "no load can be held"
        if self.status is CapacityStatus.SOLVER_FAILED:
            return "undecided: the capacity LP failed"
        parts = [f"joint {j}" for j in self.binding_joints]
        if not parts:
            parts = [f"friction at {c}" for c in self.binding_contacts] or ["the cones"]
        return ", ".join(parts)


@frozen_dataclass()
class BudgetContact:
    """One contact of the budget.

    Attributes:
        name: the fingertip's label.
        frame: the robot frame it is fixed to.
        wMc: world pose of its contact frame (a fresh ``pin.SE3`` on each read).
        force: its force in the contact basis [N, N m] (read-only).
        friction_utilisation: ``|f_t| / (mu f_n)`` (and torsion) against the
            TRUE mu and gamma; 1 = slipping, at most ``1 / S``.
        cone_margin: normal-force slack in the true exact cone [N]: how much
            the normal force could drop before the contact slips.
        normal_force: ``f_n`` [N].
    """

    name: str
    frame: str
    wMc: PoseField = PoseField()
    force: np.ndarray
    friction_utilisation: float
    cone_margin: float
    normal_force: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "force", read_only(self.force))

    @property
    def unloaded(self) -> bool:
        """Whether the contact carries no load (``f_n <= UNLOADED_FORCE``)."""
        return self.normal_force <= UNLOADED_FORCE


@dataclass(frozen=True)
class TorqueBudget:
    """Joint torques holding an object at q, against the effort limits.

    ``q`` is the configuration (nq,); ``tau_gravity``, ``tau_grasp``, ``tau``
    and ``limits`` are (nv,), in the joint order of the model. Every array is
    a read-only copy. The inputs that reproduce the budget ride along
    (``robot``, ``q``, ``held``, ``object_mass``, ``task_wrench``,
    ``contact_model``, ``mu``, ``gamma`` (the true friction), the cones of
    ``forces``, ``objective``, ``safety_factor``, ``min_normal_force``,
    ``limits`` and ``limits_source``, ``capacity_direction``).
    ``same_as_min_norm`` says whether the objective's forces equal the
    min-norm forces (to :data:`SAME_FORCES_TOLERANCE`); True for ``min_norm``.
    ``contact_poses`` (k, 4, 4) are the world poses ``wMc`` of the contact frames
    at q, homogeneous; ``contacts`` gives each contact's values (built on first read).
    """

    status: BudgetStatus
    robot: str
    q: np.ndarray
    joint_names: tuple[str, ...]
    tau_gravity: np.ndarray
    tau_grasp: np.ndarray
    tau: np.ndarray
    limits: np.ndarray
    limits_source: tuple[str, ...]
    contact_poses: np.ndarray
    forces: ContactForces
    w_ext: np.ndarray
    held: HeldObject
    object_mass: float
    task_wrench: np.ndarray
    contact_model: ContactModel
    mu: float
    gamma: float
    objective: BudgetObjective
    safety_factor: float
    min_normal_force: float
    same_as_min_norm: bool
    capacity_direction: np.ndarray | None
    capacity: Capacity
    timings: Mapping[str, float]

    def __post_init__(self) -> None:
        arrays = ("q", "tau_gravity", "tau_grasp", "tau", "limits", "w_ext", "task_wrench")
        for name in (*arrays, "contact_poses"):
            object.__setattr__(self, name, read_only(getattr(self, name)))
        if self.capacity_direction is not None:
            object.__setattr__(self, "capacity_direction", read_only(self.capacity_direction))
        object.__setattr__(self, "timings", types.MappingProxyType(dict(self.timings)))

    def __bool__(self) -> bool:
        return self.status is BudgetStatus.OK

    @functools.cached_property
    def contacts(self) -> tuple[BudgetContact, ...]:
        """Each contact's force, friction use and normal-force slack against the TRUE
        ``mu`` and ``gamma`` (:class:`BudgetContact`)."""
        model = self.contact_model
        f = self.forces.forces.reshape(len(self.held.contacts), model.dim)
        use = friction_utilisation(f, model, self.mu, self.gamma)
        slack = cone_margin(f, model, self.mu, self.gamma)
        return tuple(
            BudgetContact(
                name=c.name,
                frame=c.frame,
                wMc=ValidPose(wMc[:3, :3], wMc[:3, 3]),
                force=f_i,
                friction_utilisation=float(u),
                cone_margin=float(s),
                normal_force=float(f_i[model.normal_index]),
            )
            for c, wMc, f_i, u, s in zip(self.held.contacts, self.contact_poses, f, use, slack)
        )

    @property
    def torque_aware(self) -> bool:
        """Whether the forces were chosen for the joints (``BudgetObjective.TORQUE_AWARE``)."""
        return self.objective is BudgetObjective.TORQUE_AWARE

    @property
    def utilisation(self) -> np.ndarray:
        """``|tau_j| / limit_j`` (nv,); above 1 is over the limit."""
        return np.abs(self.tau) / self.limits

    @property
    def most_loaded_joint(self) -> str:
        """Name of the joint with the largest utilisation."""
        return self.joint_names[int(np.argmax(self.utilisation))]

    @property
    def margin(self) -> float:
        """``1 - max utilisation``: the fraction of its limit the most-loaded joint has left."""
        return float(1.0 - np.max(self.utilisation))

    def to_dict(self) -> dict[str, Any]:
        """The JSON document of this budget (schema :data:`BUDGET_SCHEMA`, ``docs/budget-json.md``).

        Plain Python values only (``json.dumps`` writes it); ``"inputs"`` holds
        every argument of :func:`torque_budget` that reproduces it.
        """
        held = self.held
        return {
            "schema": BUDGET_SCHEMA,
            "status": self.status.name,
            "robot": self.robot,
            "inputs": {
                "robot": self.robot,
                "q": self.q.tolist(),
                "object": {
                    "description": held.description,
                    "mass_kg": self.object_mass,
                    "wMo": held.wMo.homogeneous.tolist(),
                    "contacts": [
                        {
                            "name": c.name,
                            "frame": c.frame,
                            "frame_id": c.frame_id,
                            "fMc": c.fMc.homogeneous.tolist(),
                        }
                        for c in held.contacts
                    ],
                },
                "contact_model": self.contact_model.value,
                "mu": self.mu,
                "gamma_m": self.gamma,
                "cone": self.forces.approximation.value,
                "edges": self.forces.edges,
                "objective": self.objective.value,
                "safety_factor": self.safety_factor,
                "min_normal_force_n": self.min_normal_force,
                "task_wrench": self.task_wrench.tolist(),
                "effort_limits": self.limits.tolist(),
                "effort_limit_sources": list(self.limits_source),
                "capacity_direction": (
                    None if self.capacity_direction is None else self.capacity_direction.tolist()
                ),
            },
            "object": {
                "mass_kg": self.object_mass,
                "description": held.description,
                "wMo": held.wMo.homogeneous.tolist(),
            },
            "w_ext": self.w_ext.tolist(),
            "torque_aware": self.torque_aware,
            "same_as_min_norm": self.same_as_min_norm,
            "joints": [
                {
                    "name": n,
                    "tau_gravity": g,
                    "tau_grasp": s,
                    "tau": t,
                    "limit": lim,
                    "utilisation": u,
                    "limit_source": src,
                }
                for n, g, s, t, lim, u, src in zip(
                    self.joint_names,
                    self.tau_gravity.tolist(),
                    self.tau_grasp.tolist(),
                    self.tau.tolist(),
                    self.limits.tolist(),
                    self.utilisation.tolist(),
                    self.limits_source,
                )
            ],
            "contacts": [
                {
                    "name": c.name,
                    "frame": c.frame,
                    "wMc": c.wMc.homogeneous.tolist(),
                    "force": c.force.tolist(),
                    "friction_utilisation": c.friction_utilisation,
                    "cone_margin": c.cone_margin,
                    "normal_force": c.normal_force,
                    "unloaded": c.unloaded,
                }
                for c in self.contacts
            ],
            "forces": {
                "status": self.forces.status.name,
                "objective": self.forces.objective.value,
                "cone": self.forces.approximation.value,
                "edges": self.forces.edges,
                "residual": self.forces.residual,
            },
            "most_loaded_joint": self.most_loaded_joint,
            "margin": self.margin,
            "capacity": {
                "status": self.capacity.status.name,
                "quantity": self.capacity.quantity,
                "value": self.capacity.value,
                "binding_joints": list(self.capacity.binding_joints),
                "binding_contacts": list(self.capacity.binding_contacts),
            },
            "timings_s": dict(self.timings),
        }


_VELOCITY_NAMES: weakref.WeakKeyDictionary[pin.Model, tuple[str, ...]] = weakref.WeakKeyDictionary()


def velocity_names(model: pin.Model) -> tuple[str, ...]:
    """Name of each velocity coordinate (joint name, suffixed by the axis for multi-dof joints).

    Computed once per model (the names of a model do not change).
    """
    names = _VELOCITY_NAMES.get(model)
    if names is None:
        listed: list[str] = []
        for nv, name in zip(list(model.nvs)[1:], list(model.names)[1:]):
            listed += [name] if nv == 1 else [f"{name}[{i}]" for i in range(nv)]
        names = _VELOCITY_NAMES[model] = tuple(listed)
    return names


# --- step 1: inputs ----------------------------------------------------------------------


@dataclass(frozen=True)
class _Inputs:
    """The budget's arguments, validated (and copied) once; later steps trust them."""

    q: np.ndarray
    held: HeldObject
    mass: float
    task_w: np.ndarray
    model: ContactModel
    mu: float
    gamma: float
    cone: ConeApproximation
    edges: int
    objective: BudgetObjective
    safety_factor: float
    min_normal_force: float
    limits: np.ndarray
    sources: tuple[str, ...]
    capacity_direction: np.ndarray | None


def _limits(robot: Robot, effort_limits: npt.ArrayLike | None) -> tuple[np.ndarray, tuple]:
    nv = robot.model.nv
    if effort_limits is None:
        return read_only(robot.effort_limits), tuple(robot.limits_source)
    limits = as_array("effort_limits", effort_limits, (nv,))
    if np.any(limits <= 0.0):
        raise InvalidValueError("effort_limits", limits, "every limit > 0 [N m or N]")
    return read_only(limits), ("user override",) * nv


def _objective(objective: BudgetObjective | str, torque_aware: bool) -> BudgetObjective:
    """The objective; ``torque_aware=True`` is an alias of ``objective="torque_aware"``."""
    chosen = BudgetObjective.parse(objective)
    if not torque_aware:
        return chosen
    if chosen not in (BudgetObjective.MIN_NORM, BudgetObjective.TORQUE_AWARE):
        raise InvalidValueError(
            "torque_aware", torque_aware, f"False with objective={chosen.value!r}"
        )
    return BudgetObjective.TORQUE_AWARE


def _inputs(
    robot: Robot,
    q: npt.ArrayLike,
    held: HeldObject | None,
    object_mass: float,
    task_wrench: npt.ArrayLike | None,
    model: ContactModel | str,
    mu: float,
    gamma: float,
    cone: ConeApproximation | str,
    edges: int,
    objective: BudgetObjective | str,
    torque_aware: bool,
    safety_factor: float,
    min_normal_force: float,
    effort_limits: npt.ArrayLike | None,
    capacity_direction: npt.ArrayLike | None,
    allow_outside_limits: bool = False,
) -> _Inputs:
    """Every argument of :func:`torque_budget` checked once (the steps trust them)."""
    for flag, value in (
        ("torque_aware", torque_aware),
        ("allow_outside_limits", allow_outside_limits),
    ):
        if not isinstance(value, (bool, np.bool_)):
            raise InvalidValueError(flag, value, "True or False")
    pin_model = check_robot("robot", robot)
    q = read_only(as_array("q", q, (pin_model.nq,)))
    if not allow_outside_limits:
        check_joint_limits("q", pin_model, q)
    if held is not None and not isinstance(held, HeldObject):
        raise InvalidValueError("held", held, "a statics.HeldObject or None")
    limits, sources = _limits(robot, effort_limits)
    held = robot.place_object(q) if held is None else held
    if not held.contacts:
        raise InvalidValueError("held.contacts", held.contacts, "at least one contact")
    for c in held.contacts:
        if not 0 <= c.frame_id < robot.model.nframes:
            raise InvalidValueError(f"frame_id of {c.name!r}", c.frame_id, "a frame of the model")
    allowed = f"a finite mass in [0, {MAX_LOAD:g}] [kg]"
    mass = as_real("object_mass", object_mass, allowed)
    if not 0.0 <= mass <= MAX_LOAD:
        raise InvalidValueError("object_mass", object_mass, allowed)
    factor = as_real("safety_factor", safety_factor, "a finite factor >= 1")
    if not factor >= 1.0:
        raise InvalidValueError("safety_factor", safety_factor, "a finite factor >= 1")
    f_min = as_real("min_normal_force", min_normal_force, "a finite force >= 0 [N]")
    if not 0.0 <= f_min <= MAX_LOAD:
        raise InvalidValueError("min_normal_force", min_normal_force, "a finite force >= 0 [N]")
    contact_model = ContactModel.parse(model)
    mu_, gamma_ = check_friction(contact_model, mu, gamma)
    task_w = np.zeros(6) if task_wrench is None else as_array("task_wrench", task_wrench, (6,))
    if np.abs(task_w).max() > MAX_LOAD:
        raise InvalidValueError("task_wrench", task_w, f"loads of at most {MAX_LOAD:g} [N, N m]")
    direction = (
        None
        if capacity_direction is None
        else read_only(as_array("capacity_direction", capacity_direction, (6,)))
    )
    return _Inputs(
        q=q,
        held=held,
        mass=mass,
        task_w=read_only(task_w),
        model=contact_model,
        mu=mu_,
        gamma=gamma_,
        cone=ConeApproximation.parse(cone),
        edges=edges,
        objective=_objective(objective, torque_aware),
        safety_factor=factor,
        min_normal_force=f_min,
        limits=limits,
        sources=sources,
        capacity_direction=direction,
    )


# --- step 2: kinematics --------------------------------------------------------------------


@dataclass(frozen=True)
class _Kinematics:
    """What the configuration gives: contact poses, torque map and gravity torques."""

    wMcs: tuple[pin.SE3, ...]
    T: np.ndarray
    tau_gravity: np.ndarray


@dataclass(frozen=True)
class _ContactFrames:
    """The contacts' frames, read once: frame ids, placements ``fMc`` and the maps
    ``cXf^T B`` (k, 6, d) from contact forces to wrenches in the link frames, so that
    ``T_i = J_f^T cXf^T B`` with ``J_f`` the LOCAL frame Jacobian (``J_c = cXf J_f``)."""

    frame_ids: tuple[int, ...]
    fMcs: tuple[pin.SE3, ...]
    wrench_maps: np.ndarray


def _contact_frames(inputs: _Inputs) -> _ContactFrames:
    contacts = inputs.held.contacts
    fMcs = tuple(c.fMc for c in contacts)  # validated when each FingerContact was built
    maps = np.array([fMc.inverse().toActionMatrix().T @ inputs.model.basis for fMc in fMcs])
    return _ContactFrames(tuple(c.frame_id for c in contacts), fMcs, maps)


def _kinematics(
    pin_model: pin.Model, frames: _ContactFrames, q: np.ndarray, poses: bool = True
) -> _Kinematics:
    """Forward kinematics, ``T`` and ``g(q)`` in this thread's ``pin.Data`` (thread safe);
    what is kept is copied out of it. ``poses=False`` leaves ``wMcs`` empty."""
    data = thread_data(pin_model)
    pin.computeJointJacobians(pin_model, data, q)
    pin.updateFramePlacements(pin_model, data)
    ids = frames.frame_ids
    J_f = np.array([pin.getFrameJacobian(pin_model, data, fid, pin.LOCAL) for fid in ids])
    T_blocks = np.swapaxes(J_f, 1, 2) @ frames.wrench_maps  # (k, nv, d)
    T = np.swapaxes(T_blocks, 0, 1).reshape(pin_model.nv, -1)
    wMcs = tuple(data.oMf[fid] * fMc for fid, fMc in zip(ids, frames.fMcs)) if poses else ()
    tau_gravity = pin.computeGeneralizedGravity(pin_model, data, q).copy()
    return _Kinematics(wMcs, T, tau_gravity)


# --- step 3: grasp ----------------------------------------------------------------------------


def _grasp(inputs: _Inputs, wMo: pin.SE3, wMcs: Sequence[pin.SE3]) -> Grasp:
    """The contacts in the object frame, ``oMc = wMo^-1 wMc``, with the design friction
    ``mu / S`` and ``gamma / S`` (checked once for all of them)."""
    S = inputs.safety_factor
    mu, gamma = check_friction(inputs.model, inputs.mu / S, inputs.gamma / S)
    return Grasp(
        [
            Contact.checked(wMo.actInv(wMc), inputs.model, mu, gamma, c.name)
            for wMc, c in zip(wMcs, inputs.held.contacts)
        ]
    )


# --- step 4: external wrench ---------------------------------------------------------------


def _to_object(oRw: np.ndarray, w_world: np.ndarray) -> np.ndarray:
    """A wrench about the object origin from world axes to object axes (``oRw`` (3, 3), or
    (N, 3, 3) for N poses: then (N, 6))."""
    return np.concatenate((oRw @ w_world[:3], oRw @ w_world[3:]), axis=-1)


@dataclass(frozen=True)
class _Loads:
    """Object-frame wrenches: gravity per kg, the task load, and their sum ``w_ext``
    ((6,) each, or (N, 6) for N poses)."""

    per_kg: np.ndarray
    task_o: np.ndarray
    w_ext: np.ndarray


def _external_wrench(inputs: _Inputs, oRw: np.ndarray, gravity_w: np.ndarray) -> _Loads:
    """The loads at the object's orientation ``oRw`` (3, 3), or at each of (N, 3, 3)."""
    per_kg = np.zeros((*oRw.shape[:-2], 6))
    per_kg[..., :3] = oRw @ gravity_w  # gravity on 1 kg at the object origin, object axes
    task_o = _to_object(oRw, inputs.task_w)
    return _Loads(per_kg, task_o, inputs.mass * per_kg + task_o)


# --- step 5: forces -----------------------------------------------------------------------------


@dataclass(frozen=True)
class _Design:
    """The force problem's data shared by every solve of one configuration.

    ``G`` grasp map, ``H`` design-cone faces (``H f <= 0``), ``T`` torque map,
    ``g`` gravity torques, ``normal`` the indices of the normal forces in ``f``,
    ``f_min`` the least normal force [N].
    """

    G: np.ndarray
    H: np.ndarray
    T: np.ndarray
    g: np.ndarray
    limits: np.ndarray
    normal: np.ndarray
    f_min: float

    @property
    def m(self) -> int:
        return self.G.shape[1]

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
        slack = scale * self.limits
        return np.concatenate([np.zeros(self.H.shape[0]), slack - self.g, slack + self.g])


def _design(grasp: Grasp, inputs: _Inputs, kin: _Kinematics) -> _Design:
    normal = np.array([s.start + inputs.model.normal_index for s in grasp.slices])
    return _Design(
        G=grasp.grasp_map(),
        H=grasp.face_matrix(inputs.edges, inputs.cone),
        T=kin.T,
        g=kin.tau_gravity,
        limits=inputs.limits,
        normal=normal,
        f_min=inputs.min_normal_force,
    )


def _lp(
    d: _Design,
    w_fixed: np.ndarray,
    *,
    y_equality: np.ndarray,
    y_rows: np.ndarray,
    scale: float,
    maximise: bool,
    y_bounds: tuple[float, float],
    f_max: float = np.inf,
    name: str,
) -> PiqpProblem:
    """LP over ``x = (f, y)``: ``min -+y`` s.t. ``G f + y y_equality = -w_fixed``,
    ``[H; T; -T] f + y y_rows <= [0; scale lim - g; scale lim + g]``, the normal-force
    bounds and ``y_bounds``."""
    m = d.m
    G_in, h = d.joint_rows(y_rows, scale)
    f_lower, f_upper = d.bounds(f_max)
    c = np.zeros(m + 1)
    c[m] = -1.0 if maximise else 1.0
    program = QuadraticProgram(
        np.zeros((m + 1, m + 1)),
        c,
        np.hstack([d.G, y_equality[:, None]]),
        -w_fixed,
        G_in,
        h,
        np.append(f_lower, y_bounds[0]),
        np.append(f_upper, y_bounds[1]),
    )
    return PiqpProblem(program, name=name)


def _utilisation_lp(d: _Design, w_ext: np.ndarray) -> Solution:
    """``min y`` s.t. equilibrium, design cones, ``|g + T f| <= y limits``: the
    smallest achievable largest utilisation ``u*``."""
    y_rows = np.r_[np.zeros(d.H.shape[0]), -d.limits]
    return _lp(
        d,
        w_ext,
        y_equality=np.zeros(6),
        y_rows=y_rows,
        scale=0.0,
        maximise=False,
        y_bounds=(0.0, np.inf),
        name="torque-aware utilisation",
    ).solve()


def _min_norm_within(d: _Design, w_ext: np.ndarray, utilisation: float) -> Solution:
    """Min-norm forces with ``|g + T f| <= utilisation limits`` (and cones, equilibrium)."""
    G_in, h = d.joint_rows(None, utilisation)
    program = QuadraticProgram(
        np.eye(d.m),
        np.zeros(d.m),
        d.G,
        -w_ext,
        G_in,
        h,
        *d.bounds(),
    )
    return PiqpProblem(program, name="torque-aware forces").solve()


def _max_margin(d: _Design, w_ext: np.ndarray) -> Solution:
    """``max t`` with every ``f_i - t e_n`` in its design cone, within the limits.

    When no forces meet every limit, the limits are scaled by the torque-aware
    ``u*`` (the same problem re-solved with ``update``).
    """
    e_n = np.zeros(d.m)
    e_n[d.normal] = 1.0
    y_rows = np.r_[-d.H @ e_n, np.zeros(d.T.shape[0])]
    problem = _lp(
        d,
        w_ext,
        y_equality=np.zeros(6),
        y_rows=y_rows,
        scale=1.0,
        maximise=True,
        y_bounds=(0.0, np.inf),  # t >= 0: the forces themselves lie in the cones
        f_max=MAX_MARGIN_NORMAL_FORCE,
        name="max-margin forces",
    )
    solution = problem.solve()
    if solution.status is not SolverStatus.INFEASIBLE:
        return solution
    utilisation = _utilisation_lp(d, w_ext)
    if not utilisation:
        return utilisation
    problem.update(h=d.joint_h(float(utilisation.x[-1]) + TORQUE_AWARE_SLACK))
    return problem.solve()


@dataclass(frozen=True)
class _Forces:
    """The forces of the objective, and the min-norm forces they are compared with."""

    chosen: ContactForces
    min_norm: ContactForces

    @property
    def same_as_min_norm(self) -> bool:
        a, b = self.chosen.forces, self.min_norm.forces
        scale = max(1.0, float(np.max(np.abs(b))))
        return bool(np.max(np.abs(a - b)) <= SAME_FORCES_TOLERANCE * scale)


def _forces(
    grasp: Grasp,
    d: _Design,
    w_ext: np.ndarray,
    inputs: _Inputs,
    problems: _Problems | None = None,
) -> _Forces:
    """Min-norm forces; for the other objectives, then theirs (a failed solve is a failure
    status, never replaced by other forces). ``problems`` keeps the min-norm problem from
    one configuration to the next (a sweep); the default is a new one."""
    start = time.perf_counter()
    problems = _Problems() if problems is None else problems
    # The exact optimum of PIQP's active set where it certifies it, as in a sweep.
    min_norm = problems.force_solver(grasp, inputs).solve(w_ext, polish=True)
    if inputs.objective is BudgetObjective.MIN_NORM or not min_norm:
        return _Forces(min_norm, min_norm)
    iterations = min_norm.iterations
    if inputs.objective is BudgetObjective.TORQUE_AWARE:
        lp = _utilisation_lp(d, w_ext)
        solution = _min_norm_within(d, w_ext, float(lp.x[-1]) + TORQUE_AWARE_SLACK) if lp else lp
        iterations += lp.iterations + (solution.iterations if lp else 0)
        margin = -float(np.max(d.H @ solution.x[: d.m]))
    else:
        solution = _max_margin(d, w_ext)
        iterations += solution.iterations
        margin = float(solution.x[-1])
    f = solution.x[: d.m]
    chosen = ContactForces(
        status=ForceStatus.OPTIMAL if solution else failure_status(solution.status),
        forces=f,
        w_ext=w_ext,
        residual_wrench=d.G @ f + w_ext,
        margin=margin,
        objective=inputs.objective,
        approximation=inputs.cone,
        edges=inputs.edges,
        solve_time=time.perf_counter() - start,
        iterations=iterations,
        grasp=grasp,
    )
    return _Forces(chosen, min_norm)


#: Largest entry difference between two grasp maps [m or 1] for which one force problem serves both.
SAME_GRASP_TOLERANCE = 1e-12


class _Problems:
    """The min-norm contact-force problem kept from one configuration to the next
    (:mod:`statics.manipulator.sweep`): while the grasp map stays the same (to
    :data:`SAME_GRASP_TOLERANCE`; the object is fixed in the hand), each wrench is
    re-solved with PIQP's ``update``.

    The torque-aware and max-margin LPs are set up at every configuration: their
    matrices hold ``T(q)``, and their optimal forces are not unique, so only the same
    setup reproduces the one-configuration budget's forces to 1e-9. (The capacity LPs
    are certified vertices, unique optima: :func:`_capacities`.)
    """

    def __init__(self) -> None:
        self._solver: ContactForceSolver | None = None

    def force_solver(self, grasp: Grasp, inputs: _Inputs) -> ContactForceSolver:
        """The kept solver if it fits ``grasp`` and the options, else a new one."""
        f_min = inputs.min_normal_force
        bounds = None if f_min == 0.0 else (f_min, np.inf)  # None: the solver's own f_n >= 0
        solver = self._solver
        if (
            solver is None
            or solver.approximation is not inputs.cone
            or solver.edges != inputs.edges
            or solver.normal_bounds[0, 0] != f_min
            or not _same_grasp(solver.grasp, grasp)
        ):
            solver = ContactForceSolver(
                grasp, cone=inputs.cone, edges=inputs.edges, normal_bounds=bounds
            )
            self._solver = solver
        return solver


def _same_grasp(a: Grasp, b: Grasp) -> bool:
    """Same contacts (models, friction) and grasp maps equal to :data:`SAME_GRASP_TOLERANCE`."""
    if a is b:
        return True
    same_contacts = len(a) == len(b) and all(
        (x.model, x.mu, x.gamma) == (y.model, y.mu, y.gamma) for x, y in zip(a.contacts, b.contacts)
    )
    return same_contacts and bool(
        np.max(np.abs(a.grasp_map() - b.grasp_map())) <= SAME_GRASP_TOLERANCE
    )


# --- step 7: capacity ---------------------------------------------------------------------------


def _capacity_lps(
    d: _Design, T: np.ndarray, g: np.ndarray, direction: np.ndarray, w_fixed: np.ndarray
) -> LpBatch:
    """The capacity LPs of N configurations of one grasp, over ``x = (f, y)``:
    ``min -y`` s.t. ``G f + y direction_i = -w_fixed_i``, ``H f <= 0``,
    ``|g_i + T_i f| <= limits``, ``f_n >= f_min`` and ``0 <= y <= CAPACITY_CEILING``,
    every inequality a row of ``C x <= d``. ``T`` (N, nv, m), ``g`` (N, nv),
    ``direction`` and ``w_fixed`` (N, 6)."""
    N, nv, m = T.shape
    faces, k = d.H.shape[0], len(d.normal)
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
    A = np.zeros((N, 6, m + 1))
    A[:, :, :m] = d.G
    A[:, :, m] = direction
    c = np.zeros(m + 1)
    c[m] = -1.0
    return LpBatch(c, A, -w_fixed, C, h)


def _solve_capacity(lps: LpBatch, vertices: VertexCache) -> tuple[list[CapacityStatus], np.ndarray]:
    """Status (BOUNDED, NONE or SOLVER_FAILED) and optimum ``x = (f, y)`` (N, m + 1) of
    each capacity LP: the unique optimum certified by an active set of ``vertices``, or
    else PIQP's (replaced by its exact vertex when its own active set certifies it, which
    ``vertices`` then keeps; :mod:`statics.solvers.vertex`)."""
    statuses = [CapacityStatus.BOUNDED] * len(lps)
    n = len(lps.c)
    free = np.full(n, np.inf)
    found: dict[int, np.ndarray] = {}

    def solve_one(i: int) -> LpOptimum | None:
        program = QuadraticProgram(
            np.zeros((n, n)),
            lps.c,
            lps.A[i],
            lps.b[i],
            lps.C[i],
            lps.d[i],
            -free,
            free,
        )
        solution = PiqpProblem(program, name="capacity").solve()
        if solution.status is SolverStatus.INFEASIBLE:
            statuses[i] = CapacityStatus.NONE
        elif not solution:
            statuses[i] = CapacityStatus.SOLVER_FAILED
        else:
            found[i] = solution.x
            return solution.x, solution.z
        return None

    certified, X = vertices.solve(lps, solve_one)
    for i, x in found.items():
        if not certified[i]:
            X[i] = x
    return statuses, X


@dataclass(frozen=True)
class _Capacities:
    """Capacities of N configurations: statuses, values (N,) and what binds them,
    joints (N, nv) and contacts (N, k), as booleans."""

    status: list[CapacityStatus]
    value: np.ndarray
    binding_joints: np.ndarray
    binding_contacts: np.ndarray


def _capacities(
    d: _Design,
    T: np.ndarray,
    g: np.ndarray,
    direction: np.ndarray,
    w_fixed: np.ndarray,
    vertices: VertexCache,
) -> _Capacities:
    """Largest ``y`` with ``G f + y direction = -w_fixed`` within the design cones, the
    minimum normal force and every limit (the forces free), at N configurations of one
    grasp (``T`` (N, nv, m), ``g`` (N, nv); ``direction``, ``w_fixed`` (N, 6))."""
    statuses, X = _solve_capacity(_capacity_lps(d, T, g, direction, w_fixed), vertices)
    f, y = X[:, : d.m], X[:, d.m].copy()
    bounded = np.array([s is CapacityStatus.BOUNDED for s in statuses])
    y[~bounded] = 0.0
    at_ceiling = bounded & (y >= CAPACITY_CEILING * (1.0 - 1e-9))
    for i in np.flatnonzero(at_ceiling):
        statuses[i] = CapacityStatus.UNBOUNDED
    binding = bounded & ~at_ceiling
    utilisation = np.abs(g + (T @ f[..., None])[..., 0]) / d.limits
    joints = binding[:, None] & (utilisation >= 1.0 - BINDING_TOLERANCE)
    scale = np.maximum(1.0, np.abs(f).max(axis=1))
    # Polyhedral normal-force slack of each contact, -max(H_i f_i) (every contact has the
    # same number of faces, each with -1 at f_n).
    margins = -(f @ d.H.T).reshape(len(f), len(d.normal), -1).max(axis=2)
    contacts = binding[:, None] & (margins <= BINDING_TOLERANCE * scale[:, None])
    return _Capacities(statuses, y, joints, contacts)


def _capacity_loads(
    inputs: _Inputs, loads: _Loads, oRw: np.ndarray
) -> tuple[np.ndarray, np.ndarray, str]:
    """The capacity's direction and fixed load (object axes, like ``loads``) and its quantity."""
    if inputs.capacity_direction is None:
        return loads.per_kg, loads.task_o, "mass"
    direction = _to_object(oRw, inputs.capacity_direction)
    return direction, inputs.mass * loads.per_kg, "task_wrench_scale"


def _capacity(
    grasp: Grasp,
    d: _Design,
    inputs: _Inputs,
    loads: _Loads,
    oRw: np.ndarray,
    joint_names: Sequence[str],
) -> Capacity:
    """The capacity at one configuration (:func:`_capacities`)."""
    direction, w_fixed, quantity = _capacity_loads(inputs, loads, oRw)
    found = _capacities(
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


# --- step 8: status -----------------------------------------------------------------------------


def _statuses(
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


class _Clock:
    """Wall time of consecutive steps [s]."""

    def __init__(self) -> None:
        self.start = self.last = time.perf_counter()
        self.laps: dict[str, float] = {}

    def lap(self, name: str) -> None:
        now = time.perf_counter()
        self.laps[name], self.last = now - self.last, now

    def total(self) -> dict[str, float]:
        return self.laps | {"total": time.perf_counter() - self.start}


def torque_budget(
    robot: Robot,
    q: npt.ArrayLike,
    held: HeldObject | None = None,
    *,
    object_mass: float = 0.3,
    task_wrench: npt.ArrayLike | None = None,
    model: ContactModel | str = ContactModel.SOFT_FINGER,
    mu: float = 0.5,
    gamma: float = 0.005,
    cone: ConeApproximation | str = ConeApproximation.INNER,
    edges: int = DEFAULT_EDGES,
    objective: BudgetObjective | str = BudgetObjective.MIN_NORM,
    safety_factor: float = DEFAULT_SAFETY_FACTOR,
    min_normal_force: float = 0.0,
    torque_aware: bool = False,
    effort_limits: npt.ArrayLike | None = None,
    capacity_direction: npt.ArrayLike | None = None,
    allow_outside_limits: bool = False,
) -> TorqueBudget:
    """Joint torques that hold an object at configuration q, and the margins left.

    Thread safe: each thread works in a ``pin.Data`` of its own
    (:func:`statics.scratch.thread_data`), and the result holds copies of
    every array it was given.

    Args:
        robot: the assembly (``robots.load(name)``).
        q: configuration (nq,).
        held: object pose and contacts; default ``robot.place_object(q)``.
        object_mass: [kg]; the object's origin is its centre of mass.
        task_wrench: extra load on the object (6,) [N, N m], world axes, about
            the object origin.
        model, mu, gamma: contact model and the true friction of every contact.
        cone, edges: polyhedral friction cones.
        objective: ``"min_norm"``, ``"torque_aware"`` or ``"max_margin"``
            (:class:`BudgetObjective`, module docstring).
        safety_factor: S >= 1: the forces lie in the cones of ``mu / S`` and
            ``gamma / S`` (default 2, gripper sizing); 1 is the textbook answer.
        min_normal_force: every normal force is at least this [N] (a squeeze).
        torque_aware: alias of ``objective="torque_aware"``.
        effort_limits: (nv,) [N m or N] instead of the robot's documented ones.
        capacity_direction: a task-wrench direction (6,) (world axes) whose
            largest scale is reported as the capacity, instead of the largest mass.
        allow_outside_limits: accept a q outside the joint position limits
            (refused by default: the robot cannot be there).

    Raises:
        InvalidValueError: no robot, q outside the joint limits, a mass or friction
            coefficient that is not a real number in range, ...
        ShapeError, NonFiniteError: badly shaped or non-finite arrays.
    """
    clock = _Clock()
    inputs = _inputs(
        robot,
        q,
        held,
        object_mass,
        task_wrench,
        model,
        mu,
        gamma,
        cone,
        edges,
        objective,
        torque_aware,
        safety_factor,
        min_normal_force,
        effort_limits,
        capacity_direction,
        allow_outside_limits,
    )
    pin_model = robot.model
    kin = _kinematics(pin_model, _contact_frames(inputs), inputs.q)
    clock.lap("kinematics")

    wMo = inputs.held.wMo
    oRw = wMo.rotation.T
    grasp = _grasp(inputs, wMo, kin.wMcs)
    loads = _external_wrench(inputs, oRw, pin_model.gravity.linear)
    clock.lap("grasp_map")

    design = _design(grasp, inputs, kin)
    forces = _forces(grasp, design, loads.w_ext, inputs)
    clock.lap("forces")

    tau_grasp = kin.T @ forces.chosen.forces
    tau = kin.tau_gravity + tau_grasp
    clock.lap("torques")

    joint_names = velocity_names(pin_model)
    capacity = _capacity(grasp, design, inputs, loads, oRw, joint_names)
    clock.lap("capacity")

    return TorqueBudget(
        status=_statuses([forces.chosen.status], tau[None], inputs.limits)[0],
        robot=robot.name,
        q=inputs.q,
        joint_names=joint_names,
        tau_gravity=kin.tau_gravity,
        tau_grasp=tau_grasp,
        tau=tau,
        limits=inputs.limits,
        limits_source=inputs.sources,
        contact_poses=np.array([wMc.homogeneous for wMc in kin.wMcs]),
        forces=forces.chosen,
        w_ext=loads.w_ext,
        held=inputs.held,
        object_mass=inputs.mass,
        task_wrench=inputs.task_w,
        contact_model=inputs.model,
        mu=inputs.mu,
        gamma=inputs.gamma,
        objective=inputs.objective,
        safety_factor=inputs.safety_factor,
        min_normal_force=inputs.min_normal_force,
        same_as_min_norm=forces.same_as_min_norm,
        capacity_direction=inputs.capacity_direction,
        capacity=capacity,
        timings=clock.total(),
    )
