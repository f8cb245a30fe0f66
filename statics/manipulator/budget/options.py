"""The torque budget's options: one frozen, validated :class:`BudgetOptions`.

Every option of :func:`statics.torque_budget` and :func:`statics.sweep` (and of
the commands that run them) lives here, with its default, its unit and its
check; the budget, the sweep and the command line all take this one object, so
that an option is added once. ``BudgetOptions(**values)`` validates (strings are
accepted for the enumerations: ``model="soft"``, ``objective="max_margin"``),
:meth:`BudgetOptions.replace` returns a validated copy with some options
changed, and :meth:`BudgetOptions.to_dict` / :meth:`BudgetOptions.from_dict`
write and read the ``inputs`` of the budget's JSON document.
"""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Mapping
from typing import Any

import numpy as np
import numpy.typing as npt

from statics.choices import Choice
from statics.exceptions import InvalidValueError, UnknownNameError
from statics.limits import MAX_LOAD
from statics.model.cones import DEFAULT_EDGES, ConeApproximation, check_edges
from statics.model.contacts import ContactModel, check_friction
from statics.validation import as_array, as_real, read_only

#: Default safety factor S on friction (forces in the cones of mu / S, gamma / S).
DEFAULT_SAFETY_FACTOR = 2.0


class PassiveForces(Choice):
    """Whether the forces may use the passive internal forces of a hyperstatic grasp,
    those no joint produces (:mod:`statics.manipulator.passive`)."""

    EXCLUDE = "exclude"  # forces orthogonal to them: only what the joints can command
    ALLOW = "allow"  # a mechanical preload the gripper really has may supply them


class BudgetObjective(Choice):
    """Which contact forces the budget uses (the force solver's choices: ``Objective``)."""

    MIN_NORM = "min_norm"  # least-squares forces, ignoring the joints
    TORQUE_AWARE = "torque_aware"  # least largest joint utilisation, then min-norm among those
    MAX_MARGIN = "max_margin"  # largest smallest normal-force slack within every effort limit


def _flag(name: str, value: object) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise InvalidValueError(name, value, "True or False")
    return bool(value)


def _load(name: str, value: object, allowed: str) -> float:
    number = as_real(name, value, allowed)
    if not 0.0 <= number <= MAX_LOAD:
        raise InvalidValueError(name, value, allowed)
    return number


def _wrench(name: str, value: npt.ArrayLike) -> np.ndarray:
    w = as_array(name, value, (6,))
    if np.abs(w).max() > MAX_LOAD:
        raise InvalidValueError(name, w, f"loads of at most {MAX_LOAD:g} [N, N m]")
    return read_only(w)


@dataclasses.dataclass(frozen=True, eq=False)
class BudgetOptions:
    """The options of a torque budget (and of a sweep of budgets), validated.

    Attributes:
        object_mass: [kg]; the object's origin is its centre of mass.
        task_wrench: extra load on the object (6,) [N, N m], world axes, about the
            object origin (read-only; zero by default).
        model: the contact model of every contact (:class:`statics.ContactModel`).
        mu: the true friction coefficient; gamma: the true torsional friction [m]
            (0 for the models without torsion, whatever was given).
        cone, edges: the polyhedral friction cones.
        objective: ``"min_norm"``, ``"torque_aware"`` or ``"max_margin"``
            (:class:`BudgetObjective`).
        safety_factor: S >= 1: the forces lie in the cones of ``mu / S`` and
            ``gamma / S`` (gripper sizing, default 2); 1 is the textbook answer.
        min_normal_force: every normal force is at least this [N] (a squeeze).
        effort_limits: (nv,) [N m or N] instead of the robot's documented ones
            (None: the robot's; the length is checked against the robot).
        capacity_direction: a task-wrench direction (6,) (world axes) whose largest
            scale is the capacity, instead of the largest mass (None: the mass).
        allow_outside_limits: accept configurations outside the joint position limits.
        passive_internal_forces: ``"exclude"`` (default): the forces use no internal
            force that no joint produces; ``"allow"``: they may (a real preload).
    """

    object_mass: float = 0.3
    task_wrench: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(6))
    model: ContactModel = ContactModel.SOFT_FINGER
    mu: float = 0.5
    gamma: float = 0.005
    cone: ConeApproximation = ConeApproximation.INNER
    edges: int = DEFAULT_EDGES
    objective: BudgetObjective = BudgetObjective.MIN_NORM
    safety_factor: float = DEFAULT_SAFETY_FACTOR
    min_normal_force: float = 0.0
    effort_limits: np.ndarray | None = None
    capacity_direction: np.ndarray | None = None
    allow_outside_limits: bool = False
    passive_internal_forces: PassiveForces = PassiveForces.EXCLUDE

    def __post_init__(self) -> None:
        model = ContactModel.parse(self.model)
        gamma = self.gamma if model.has_torsion else 0.0
        mu, gamma = check_friction(model, self.mu, gamma)
        factor = as_real("safety_factor", self.safety_factor, "a finite factor >= 1")
        if not factor >= 1.0:
            raise InvalidValueError("safety_factor", self.safety_factor, "a finite factor >= 1")
        values = {
            "object_mass": _load(
                "object_mass", self.object_mass, f"a finite mass in [0, {MAX_LOAD:g}] [kg]"
            ),
            "task_wrench": _wrench("task_wrench", self.task_wrench),
            "model": model,
            "mu": mu,
            "gamma": gamma,
            "cone": ConeApproximation.parse(self.cone),
            "edges": check_edges(self.edges),
            "objective": BudgetObjective.parse(self.objective),
            "safety_factor": factor,
            "min_normal_force": _load(
                "min_normal_force", self.min_normal_force, "a finite force >= 0 [N]"
            ),
            "effort_limits": None if self.effort_limits is None else _limits(self.effort_limits),
            "capacity_direction": (
                None
                if self.capacity_direction is None
                else _wrench("capacity_direction", self.capacity_direction)
            ),
            "allow_outside_limits": _flag("allow_outside_limits", self.allow_outside_limits),
            "passive_internal_forces": PassiveForces.parse(self.passive_internal_forces),
        }
        for name, value in values.items():
            object.__setattr__(self, name, value)

    def replace(self, **overrides: Any) -> BudgetOptions:
        """A validated copy with ``overrides`` changed.

        ``torque_aware=True`` is the deprecated spelling of ``objective="torque_aware"``
        (a :class:`DeprecationWarning`).

        Raises:
            UnknownNameError: a name that is not an option (close matches listed).
            InvalidValueError, ShapeError, NonFiniteError: a value out of its range.
        """
        if "torque_aware" in overrides:
            overrides = dict(overrides)
            overrides["objective"] = _deprecated_torque_aware(
                overrides.pop("torque_aware"), overrides.get("objective", self.objective)
            )
        names = {f.name for f in dataclasses.fields(self)}
        for name in overrides:
            if name not in names:
                raise UnknownNameError("budget option", name, sorted(names))
        return dataclasses.replace(self, **overrides) if overrides else self

    @classmethod
    def of(cls, options: BudgetOptions | None = None, **overrides: Any) -> BudgetOptions:
        """``options`` (default: the defaults) with ``overrides``: what the budget, the
        sweep and the wrench capacity make of their ``options`` and keyword arguments."""
        if options is not None and not isinstance(options, BudgetOptions):
            raise InvalidValueError("options", options, "a statics.BudgetOptions or None")
        return (cls() if options is None else options).replace(**overrides)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, BudgetOptions):
            return NotImplemented
        return self.to_dict() == other.to_dict()

    __hash__ = None  # type: ignore[assignment]  # arrays inside: compare, do not hash

    @property
    def design_mu(self) -> float:
        """``mu / S``: the friction of the cones the forces lie in."""
        return self.mu / self.safety_factor

    @property
    def design_gamma(self) -> float:
        """``gamma / S`` [m]."""
        return self.gamma / self.safety_factor

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON values, keyed as in the budget document's ``inputs``."""
        return {
            "object_mass_kg": self.object_mass,
            "task_wrench": self.task_wrench.tolist(),
            "contact_model": self.model.value,
            "mu": self.mu,
            "gamma_m": self.gamma,
            "cone": self.cone.value,
            "edges": self.edges,
            "objective": self.objective.value,
            "safety_factor": self.safety_factor,
            "min_normal_force_n": self.min_normal_force,
            "effort_limits": None if self.effort_limits is None else self.effort_limits.tolist(),
            "capacity_direction": (
                None if self.capacity_direction is None else self.capacity_direction.tolist()
            ),
            "allow_outside_limits": self.allow_outside_limits,
            "passive_internal_forces": self.passive_internal_forces.value,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> BudgetOptions:
        """The options of :meth:`to_dict` (or of a budget document's ``inputs``, whose
        other keys, :data:`NOT_OPTIONS`, are skipped); missing keys keep their defaults.

        Raises:
            UnknownNameError: a key that is neither an option nor one of :data:`NOT_OPTIONS`.
        """
        if not isinstance(data, Mapping):
            raise InvalidValueError("options", data, "a mapping of option names to values")
        names = {key: name for name, key in _DOCUMENT_KEYS.items()}
        values = {}
        for key, value in data.items():
            if key in NOT_OPTIONS:
                continue
            if key not in names:
                raise UnknownNameError("budget option key", key, sorted(names))
            values[names[key]] = value
        return cls(**values)


#: Keys of a budget document's ``inputs`` that are not options (the robot, q and object).
NOT_OPTIONS = ("robot", "q", "object")
#: The document key of each option.
_DOCUMENT_KEYS = {
    "object_mass": "object_mass_kg",
    "task_wrench": "task_wrench",
    "model": "contact_model",
    "mu": "mu",
    "gamma": "gamma_m",
    "cone": "cone",
    "edges": "edges",
    "objective": "objective",
    "safety_factor": "safety_factor",
    "min_normal_force": "min_normal_force_n",
    "effort_limits": "effort_limits",
    "capacity_direction": "capacity_direction",
    "allow_outside_limits": "allow_outside_limits",
    "passive_internal_forces": "passive_internal_forces",
}


def _limits(value: npt.ArrayLike) -> np.ndarray:
    limits = as_array("effort_limits", value, (None,))
    if np.any(limits <= 0.0):
        raise InvalidValueError("effort_limits", limits, "every limit > 0 [N m or N]")
    return read_only(limits)


def _deprecated_torque_aware(torque_aware: object, objective: object) -> BudgetObjective:
    """The objective that ``torque_aware`` spells (with a :class:`DeprecationWarning`)."""
    chosen = BudgetObjective.parse(objective)  # type: ignore[arg-type]
    warnings.warn(
        "torque_aware= is deprecated: use objective='torque_aware'",
        DeprecationWarning,
        stacklevel=5,
    )
    if not _flag("torque_aware", torque_aware):
        return chosen
    if chosen not in (BudgetObjective.MIN_NORM, BudgetObjective.TORQUE_AWARE):
        raise InvalidValueError(
            "torque_aware", torque_aware, f"False with objective={chosen.value!r}"
        )
    return BudgetObjective.TORQUE_AWARE
