"""Fingertips: what touches the object, and the robot frame each contact is fixed to."""

from __future__ import annotations

import dataclasses
import enum

import numpy as np


class ContactKind(enum.Enum):
    """What touches the object: a fingertip sphere, a flat finger pad, or a rigid
    attachment (a payload or tool bolted at the frame: any wrench, no friction)."""

    SPHERE = "sphere"
    PAD = "pad"
    RIGID = "rigid"


@dataclasses.dataclass(frozen=True, eq=False)
class Fingertip:
    """One finger's contact geometry and the frame it is fixed to.

    Attributes:
        name: short label (``"index"``, ``"thumb"``, ``"left"``...).
        frame: name of the frame on the finger link that the contact is fixed to.
            SPHERE: the frame sits at the sphere centre. PAD: the frame sits at
            the centre of the pad's contact face, its z axis along the inward
            normal (the direction the pad pushes), x and y along the face. RIGID:
            the frame is the attachment's (the held payload's frame).
        frame_id: index of ``frame`` in the assembly's model.
        kind: :class:`ContactKind`.
        radius: sphere radius [m]; 0.0 for a flat pad and a rigid attachment.
        pad_size: PAD only: extent [m] of the contact face along the frame's
            x and y axes; None for a sphere.
        joints: names of the joints that move this finger (root to tip); empty
            for a rigid fingertip (a fixed jaw, a fork's tine, a palm pad).
        closing_direction: shape (nv,): the unit joint-velocity direction that
            closes this finger (non-zero only on its own joints), or zeros for a
            fingertip that cannot close (:attr:`can_close` False).
    """

    name: str
    frame: str
    frame_id: int
    kind: ContactKind
    radius: float
    pad_size: tuple[float, float] | None
    joints: tuple[str, ...]
    closing_direction: np.ndarray

    @property
    def can_close(self) -> bool:
        """Whether the finger has a closing direction (else it stays where it is)."""
        return bool(np.any(self.closing_direction != 0.0))
