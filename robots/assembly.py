"""Robot assemblies: a Pinocchio model with its geometry, fingertips and effort limits.

An :class:`Assembly` is what :func:`robots.load` returns. It carries plain
Pinocchio objects (``pin.Model``, ``pin.GeometryModel``) plus what the statics
needs on top of them: the fingertips (the frame each contact is fixed to and
the geometry touching the object), the effort limits with their sources, and
two named configurations (``q_grasp``, ``q_open``). Arrays are read-only;
:meth:`Assembly.with_effort_limits` returns a new assembly.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from robots.fingertips import Fingertip
from robots.placement import ObjectPlacement, place_object
from statics.exceptions import InvalidValueError, UnknownNameError
from statics.validation import as_array, read_only


@dataclasses.dataclass(frozen=True, eq=False)
class Assembly:
    """A robot (arm, hand, or arm + hand) ready for statics.

    Attributes:
        name: the name :func:`robots.load` knows it by.
        model: kinematic and inertial model (world = Pinocchio's universe).
        collision_model: collision geometry (coal shapes and meshes).
        visual_model: visual geometry (meshes).
        fingertips: the contacts the hand can make, one per finger.
        effort_limits: shape (nv,), the largest torque [N m] (revolute joint)
            or force [N] (prismatic joint) each joint may exert. These, not
            ``model.effortLimit`` (left as the URDF says), are the limits to use.
        limits_source: shape (nv,), where each limit comes from.
        q_grasp: shape (nq,), a default configuration holding an object.
        q_open: shape (nq,), the same arm pose with the hand open.
        placement_fingertips: the fingertips :meth:`place_object` uses by
            default (None: all of them).
        description: a one-line description (the spec's ``description``).
    """

    name: str
    model: pin.Model
    collision_model: pin.GeometryModel
    visual_model: pin.GeometryModel
    fingertips: tuple[Fingertip, ...]
    effort_limits: np.ndarray
    limits_source: tuple[str, ...]
    q_grasp: np.ndarray
    q_open: np.ndarray
    placement_fingertips: tuple[str, ...] | None = None
    description: str = ""

    def __repr__(self) -> str:
        tips = ", ".join(tip.name for tip in self.fingertips)
        return (
            f"Assembly({self.name!r}, nq={self.model.nq}, nv={self.model.nv}, fingertips=({tips}))"
        )

    def place_object(
        self, q: npt.ArrayLike, fingertips: Sequence[str] | None = None
    ) -> ObjectPlacement:
        """The object placed in the hand at ``q`` from the fingertips alone.

        See :func:`robots.place_object`; ``fingertips`` defaults to
        :attr:`placement_fingertips`.
        """
        return place_object(
            self, q, self.placement_fingertips if fingertips is None else fingertips
        )

    def fingertip(self, name: str) -> Fingertip:
        """The fingertip called ``name``; :class:`UnknownNameError` if none is."""
        for tip in self.fingertips:
            if tip.name == name:
                return tip
        raise UnknownNameError("fingertip", name, [tip.name for tip in self.fingertips])

    def with_effort_limits(
        self,
        effort_limits: npt.ArrayLike | Mapping[str, float],
        source: str = "user override",
    ) -> Assembly:
        """A copy with some or all effort limits replaced.

        Args:
            effort_limits: either an array (nv,) of limits [N m or N], or a
                mapping ``{joint name: limit}`` for one-dof joints; joints not
                named keep their limits.
            source: recorded in ``limits_source`` for every replaced joint.

        Raises:
            ShapeError: the array is not (nv,).
            NonFiniteError: a limit is NaN or infinite.
            InvalidValueError: a limit is not > 0, or a named joint has several dofs.
            UnknownNameError: a named joint is not in the model.
        """
        limits = np.array(self.effort_limits)
        sources = list(self.limits_source)
        if isinstance(effort_limits, Mapping):
            for joint, value in effort_limits.items():
                index = joint_velocity_index(self.model, joint)
                limits[index] = as_array(f"effort_limits[{joint!r}]", value, ())
                sources[index] = source
        else:
            limits = as_array("effort_limits", effort_limits, (self.model.nv,)).copy()
            sources = [source] * self.model.nv
        check_effort_limits(limits)
        return dataclasses.replace(
            self, effort_limits=read_only(limits), limits_source=tuple(sources)
        )


def check_effort_limits(limits: np.ndarray) -> None:
    """Raise :class:`InvalidValueError` unless every limit is > 0."""
    if np.any(limits <= 0.0):
        raise InvalidValueError("effort_limits", limits, "every limit > 0 (N m or N)")


def joint_velocity_index(model: pin.Model, joint: str) -> int:
    """Index in the velocity vector of the one-dof joint called ``joint``.

    Raises:
        UnknownNameError: no joint has that name.
        InvalidValueError: the joint has more or fewer than one dof.
    """
    names = list(model.names)[1:]
    if joint not in names:
        raise UnknownNameError("joint", joint, names)
    joint_model = model.joints[model.getJointId(joint)]
    if joint_model.nv != 1:
        raise InvalidValueError(f"joint {joint!r}", joint_model.nv, "a one-dof joint")
    return joint_model.idx_v


def configuration(model: pin.Model, values: Mapping[str, float]) -> np.ndarray:
    """A read-only (nq,) configuration: ``pin.neutral`` with the named one-dof joints set.

    A value is the joint angle [rad] or position [m]; an unbounded revolute
    joint (nq = 2) stores the angle t as ``(cos t, sin t)``.
    """
    q = pin.neutral(model)
    for joint, value in values.items():
        joint_velocity_index(model, joint)
        joint_model = model.joints[model.getJointId(joint)]
        if joint_model.nq == 2:
            q[joint_model.idx_q : joint_model.idx_q + 2] = np.cos(value), np.sin(value)
        else:
            q[joint_model.idx_q] = value
    return read_only(q)


def closing_direction(model: pin.Model, signs: Mapping[str, float]) -> np.ndarray:
    """A read-only unit (nv,) direction along ``signs[joint]`` on each named joint.

    Raises:
        InvalidValueError: every sign is zero (or a sign is not finite).
    """
    direction = np.zeros(model.nv)
    for joint, sign in signs.items():
        direction[joint_velocity_index(model, joint)] = sign
    scale = float(np.max(np.abs(direction), initial=0.0))
    if not (np.isfinite(scale) and scale > 0.0):
        raise InvalidValueError("closing signs", dict(signs), "finite, not all zero")
    direction /= scale  # first to the largest 1, so that the norm cannot overflow
    return read_only(direction / np.linalg.norm(direction))
