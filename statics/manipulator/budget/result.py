"""What a torque budget returns: :class:`TorqueBudget`, its contacts and its capacity."""

from __future__ import annotations

import dataclasses
import enum
import functools
import types
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from statics.analysis.forces import ContactForces
from statics.manipulator.budget.document import BUDGET_SCHEMA, inputs_document
from statics.manipulator.budget.options import BudgetOptions
from statics.manipulator.passive import PassiveInternal
from statics.model.cones import cone_margin, friction_loads
from statics.types import HeldObject
from statics.validation import PoseField, ValidPose, frozen_dataclass, read_only

#: Largest mass [kg] (or wrench scale) the capacity LP searches up to.
CAPACITY_CEILING = 1e5
#: A contact whose normal force is at most this fraction of the grasp's largest carries no
#: load (a fraction, not newtons: the verdict is the same in any unit and at any load).
UNLOADED_FRACTION = 1e-6


def friction_use(f: np.ndarray, options: BudgetOptions) -> tuple[np.ndarray, np.ndarray]:
    """Friction use against the TRUE mu and gamma of contact forces ``f`` (..., k, d), and
    which contacts are unloaded (..., k): their use is 0 (it says nothing there)."""
    model = options.model
    f_n = f[..., model.normal_index]
    largest = np.max(f_n, axis=-1, keepdims=True, initial=0.0)
    unloaded = f_n <= UNLOADED_FRACTION * largest
    load = friction_loads(f, model, options.mu, options.gamma)
    return np.where(unloaded, 0.0, load / np.where(unloaded, 1.0, f_n)), unloaded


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

    def to_dict(self) -> dict[str, Any]:
        """The document's ``capacity``."""
        return {
            "status": self.status.name,
            "quantity": self.quantity,
            "value": self.value,
            "binding_joints": list(self.binding_joints),
            "binding_contacts": list(self.binding_contacts),
        }


@dataclass(frozen=True)
class Bracket:
    """The inner- and outer-polygon answers that bound an exact-cone budget's.

    Attributes:
        capacity: (inner, outer) capacities [kg or task-wrench scale].
        objective: (inner, outer) values of the objective: ``||f||`` [N] (min-norm), the
            largest utilisation (torque-aware), the smallest normal-force slack [N]
            (max-margin).
        exact: the exact objective's value.
        edges: the polygons' edges.
    """

    capacity: tuple[float, float]
    objective: tuple[float, float]
    exact: float
    edges: int


@frozen_dataclass()
class BudgetContact:
    """One contact of the budget.

    Attributes:
        name: the fingertip's label.
        frame: the robot frame it is fixed to.
        wMc: world pose of its contact frame (a fresh ``pin.SE3`` on each read).
        force: its force in the contact basis [N, N m] (read-only).
        friction_utilisation: ``|f_t| / (mu f_n)`` (and torsion) against the
            TRUE mu and gamma; 1 = slipping, at most ``1 / S``; 0 when unloaded.
        cone_margin: normal-force slack in the true exact cone [N]: how much
            the normal force could drop before the contact slips.
        normal_force: ``f_n`` [N].
        unloaded: whether the contact carries no load (``f_n`` at most
            :data:`UNLOADED_FRACTION` of the grasp's largest).
    """

    name: str
    frame: str
    wMc: PoseField = PoseField()
    force: np.ndarray
    friction_utilisation: float
    cone_margin: float
    normal_force: float
    unloaded: bool

    def __post_init__(self) -> None:
        object.__setattr__(self, "force", read_only(self.force))

    def to_dict(self) -> dict[str, Any]:
        """The document's entry of this contact."""
        return {
            "name": self.name,
            "frame": self.frame,
            "wMc": self.wMc.homogeneous.tolist(),
            "force": self.force.tolist(),
            "friction_utilisation": self.friction_utilisation,
            "cone_margin": self.cone_margin,
            "normal_force": self.normal_force,
            "unloaded": self.unloaded,
        }


@dataclass(frozen=True)
class TorqueBudget:
    """Joint torques holding an object at q, against the effort limits.

    ``q`` is the configuration (nq,); ``tau_gravity``, ``tau_grasp``, ``tau``
    and ``limits`` are (nv,), in the joint order of the model. Every array is
    a read-only copy. The inputs that reproduce the budget ride along:
    ``robot``, ``q``, ``held``, and ``options`` (:class:`BudgetOptions`: the object's
    mass, the true friction, the cones, the objective, the safety factor...);
    ``limits`` and ``limits_source`` are the effort limits used (the options' or the
    robot's). ``same_as_min_norm`` says whether the objective's forces equal the
    min-norm forces (to ``SAME_FORCES_TOLERANCE``); True for ``min_norm``.
    ``contact_poses`` (k, 4, 4) are the world poses ``wMc`` of the contact frames
    at q, homogeneous; ``contacts`` gives each contact's values (built on first read).
    ``bracket`` (exact cones only, else None) holds the inner- and outer-polygon answers
    that bound the capacity and the objective's value (:mod:`.bracket`).
    ``passive_internal`` holds the grasp's passive internal forces (those no joint
    produces; a grasp with any is hyperstatic): unless the options allow them, the
    forces and the capacity are orthogonal to them.
    ``timings`` [s]: ``inputs``, ``placement``, ``kinematics``, ``grasp``, ``forces``,
    ``capacity`` and ``total``.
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
    options: BudgetOptions
    same_as_min_norm: bool
    passive_internal: PassiveInternal
    capacity: Capacity
    bracket: Bracket | None
    timings: Mapping[str, float]

    def __post_init__(self) -> None:
        for name in ("q", "tau_gravity", "tau_grasp", "tau", "limits", "w_ext", "contact_poses"):
            object.__setattr__(self, name, read_only(getattr(self, name)))
        object.__setattr__(self, "timings", types.MappingProxyType(dict(self.timings)))

    def __bool__(self) -> bool:
        return self.status is BudgetStatus.OK

    @functools.cached_property
    def contacts(self) -> tuple[BudgetContact, ...]:
        """Each contact's force, friction use and normal-force slack against the TRUE
        ``mu`` and ``gamma`` (:class:`BudgetContact`)."""
        options = self.options
        model = options.model
        f = self.forces.forces.reshape(len(self.held.contacts), model.dim)
        use, unloaded = friction_use(f, options)
        slack = cone_margin(f, model, options.mu, options.gamma)
        return tuple(
            BudgetContact(
                name=c.name,
                frame=c.frame,
                wMc=ValidPose(wMc[:3, :3], wMc[:3, 3]),
                force=f_i,
                friction_utilisation=float(u),
                cone_margin=float(s),
                normal_force=float(f_i[model.normal_index]),
                unloaded=bool(free),
            )
            for c, wMc, f_i, u, s, free in zip(
                self.held.contacts, self.contact_poses, f, use, slack, unloaded
            )
        )

    @property
    def hyperstatic(self) -> bool:
        """Whether some internal force of the grasp is produced by no joint."""
        return self.passive_internal.dim > 0

    @property
    def preload(self) -> tuple[float, float]:
        """The largest normal force [N] and torsion [N m] of the forces' passive part: the
        preload that the answer relies on and no joint sets (0 unless the options allow
        passive forces)."""
        f = self.forces.forces
        return self.passive_internal.preload(f), self.passive_internal.preload(f, "torsion")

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
        everything that reproduces it (:func:`statics.manipulator.budget.read_inputs`).
        """
        held = self.held
        joints = zip(
            self.joint_names,
            self.tau_gravity.tolist(),
            self.tau_grasp.tolist(),
            self.tau.tolist(),
            self.limits.tolist(),
            self.utilisation.tolist(),
            self.limits_source,
        )
        keys = ("name", "tau_gravity", "tau_grasp", "tau", "limit", "utilisation", "limit_source")
        return {
            "schema": BUDGET_SCHEMA,
            "status": self.status.name,
            "robot": self.robot,
            "inputs": inputs_document(self.robot, self.q, held, self.options),
            "object": {
                "mass_kg": self.options.object_mass,
                "description": held.description,
                "wMo": held.wMo.homogeneous.tolist(),
            },
            "w_ext": self.w_ext.tolist(),
            "same_as_min_norm": self.same_as_min_norm,
            "passive_internal": {
                "dimension": self.passive_internal.dim,
                "basis": self.passive_internal.basis.T.tolist(),
                "excluded": self.options.passive_internal_forces.value == "exclude",
                "preload_n": self.preload[0],
                "preload_torsion_n_m": self.preload[1],
            },
            "joints": [dict(zip(keys, joint)) for joint in joints],
            "contacts": [c.to_dict() for c in self.contacts],
            "forces": {
                "status": self.forces.status.name,
                "objective": self.forces.objective.value,
                "cone": self.forces.approximation.value,
                "edges": self.forces.edges,
                "residual": self.forces.residual,
            },
            "most_loaded_joint": self.most_loaded_joint,
            "margin": self.margin,
            "capacity": self.capacity.to_dict(),
            "bracket": None if self.bracket is None else dataclasses.asdict(self.bracket),
            "timings_s": dict(self.timings),
        }
