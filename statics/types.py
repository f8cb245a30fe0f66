"""Types shared by several layers: contacts fixed on robot links, held objects, robots.

A leaf module: it imports only the bottom of the library (errors and
validation), so that geometry, torque budgets, pictures and the robot
models can all use these types without importing one another.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np
import pinocchio as pin

from statics.exceptions import InvalidValueError
from statics.validation import PoseField, frozen_dataclass


@frozen_dataclass()
class FingerContact:
    """A contact fixed on a robot link.

    Attributes:
        frame: name of the robot frame the contact is fixed to.
        frame_id: its index in the model.
        fMc: contact frame in that robot frame (z = inward normal into the object).
        name: label (the fingertip's name).
    """

    frame: str
    frame_id: int
    fMc: PoseField = PoseField()
    name: str

    def __post_init__(self) -> None:
        if isinstance(self.frame_id, bool) or int(self.frame_id) != self.frame_id:
            raise InvalidValueError("frame_id", self.frame_id, "an integer frame index")
        object.__setattr__(self, "frame_id", int(self.frame_id))


@frozen_dataclass()
class HeldObject:
    """An object at ``wMo`` (origin at its centre of mass) and the contacts on it.

    ``description`` says what the object is (e.g. ``"sphere r = 42.0 mm"``);
    ``attached``: the object is bolted to the robot at its one contact (a payload or a
    tool: ``ContactModel.RIGID``, any wrench, no friction cone), not held by friction.
    """

    wMo: PoseField = PoseField()
    contacts: tuple[FingerContact, ...]
    description: str = ""
    attached: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "contacts", tuple(self.contacts))
        if not isinstance(self.attached, bool):
            raise InvalidValueError("attached", self.attached, "True or False")
        if self.attached and len(self.contacts) != 1:
            raise InvalidValueError(
                "contacts of an attached object", len(self.contacts), "exactly one contact"
            )


class FingertipLike(Protocol):
    """What contact detection needs of a fingertip (``robots.Fingertip`` is one)."""

    @property
    def name(self) -> str: ...
    @property
    def frame(self) -> str: ...
    @property
    def frame_id(self) -> int: ...


class HandLike(Protocol):
    """What contact detection needs of a robot (``robots.Assembly`` is one)."""

    @property
    def model(self) -> pin.Model: ...
    @property
    def collision_model(self) -> pin.GeometryModel: ...
    @property
    def fingertips(self) -> Sequence[FingertipLike]: ...


class Robot(Protocol):
    """What the torque budget needs of a robot assembly (``robots.Assembly`` is one)."""

    @property
    def name(self) -> str: ...
    @property
    def model(self) -> pin.Model: ...
    @property
    def effort_limits(self) -> np.ndarray: ...
    @property
    def limits_source(self) -> tuple[str, ...]: ...
    def place_object(self, q: np.ndarray) -> HeldObject: ...
