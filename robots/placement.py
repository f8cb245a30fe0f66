"""Placing an object in the hand from the fingertips alone (no collision geometry).

Fingertip spheres (all of one radius r, centres p_i): the object is a sphere
of radius R = rho - r about the centre c of the sphere through the p_i, of
radius rho (2 tips: midway; 3: their circle; 4 or more: a least-squares fit;
see :mod:`robots.fitting`). Each contact lies on the object on the line from
c to p_i, its inward normal pointing from the fingertip to c.

A rigid attachment (a fingertip of kind ``rigid``) holds the object alone: the object
frame is the attachment's frame (a payload or a tool bolted there, ``attached``).

Finger pads, with or without spheres: the object is a box between two
opposed faces. The first pad's inward normal n is the box's z axis; every
pad must push along +n or -n (within :data:`PAD_ALIGNMENT`), the pads on each
side lie on that side's face, and a sphere touches the face nearer its centre
(the far one when only one side has pads), at ``p_i -+ r n``. The box is
centred on the mean of the contact points (midway between the faces): on
the line through two contacts, which is the only place two point contacts
can hold a weight. Its z size is the gap between the faces; its x and y
sizes cover the contacts (at least the gap: two pads give a cube). Pad
contacts are the pad frames themselves.

A placement that gives no sensible object (an open hand) raises
:class:`InvalidValueError`: the object must not be larger than
:data:`robots.fitting.MAX_SPAN_RATIO` times the largest distance between
fingertips, and the fingertips must lie on it within
:data:`robots.fitting.FIT_TOLERANCE`.

One forward-kinematics pass gives the fingertip poses as one (k, 4, 4) stack;
the fit, the contact frames and their poses in the finger and object frames
are computed for all fingertips at once. The poses computed from those (orthonormal
frames) are stored as :class:`statics.validation.ValidPose`, without being
validated again; user input is checked in :func:`place_object`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Protocol

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from robots.fingertips import ContactKind, Fingertip
from robots.fitting import check_fit, check_size, object_sphere_radius, span, sphere_through
from statics.exceptions import InvalidValueError, UnknownNameError
from statics.model.contacts import unit_tangent_frames
from statics.scratch import thread_data
from statics.types import FingerContact, HeldObject
from statics.validation import (
    PoseField,
    ValidPose,
    as_array,
    check_robot,
    freeze,
    frozen_dataclass,
)

#: Largest angle [rad] between a pad's normal and the box axis (+-n).
PAD_ALIGNMENT = np.deg2rad(5.0)
#: A box is described as a cube when its x and y sizes exceed its gap by at most
#: ``CUBE_ATOL + CUBE_RTOL * gap`` [m] (``np.allclose``'s tolerances).
CUBE_RTOL, CUBE_ATOL = 1e-5, 1e-8

_AXES = np.eye(3)


@dataclasses.dataclass(frozen=True, eq=False)
class Sphere:
    """A sphere of ``radius`` [m] centred at the object frame origin."""

    radius: float


@dataclasses.dataclass(frozen=True, eq=False)
class Box:
    """A box centred at the object frame origin, edges ``size`` (3,) [m] along its axes."""

    size: np.ndarray


@frozen_dataclass(eq=False, kw_only=True)
class PlacedContact(FingerContact):
    """One fingertip's contact with the placed object (a :class:`statics.FingerContact`).

    Attributes:
        frame, frame_id, fMc, name: as in :class:`statics.FingerContact`
            (``name`` is the fingertip's; ``fMc`` has z along the inward normal).
        p_world: (3,) contact point in the world [m].
        n_world: (3,) unit inward normal in the world (from the finger into the object).
        oMc: contact frame in the object frame, for the grasp map.
    """

    p_world: np.ndarray
    n_world: np.ndarray
    oMc: PoseField = PoseField()


@dataclasses.dataclass(frozen=True, eq=False)
class ObjectPlacement(HeldObject):
    """An object placed in the hand (a :class:`statics.HeldObject`).

    Attributes:
        wMo: object frame (at the object centre) in the world.
        contacts: one per fingertip used, in the order asked for.
        description: the shape in words.
        shape: :class:`Sphere` or :class:`Box`, centred at the object frame.
        fit_rms: rms fit residual [m]. Sphere: distance of the fingertip
            centres from the fitted sphere (0 for four tips, which fix it).
            Box: offset of the pad centres from the box axis between them.
    """

    shape: Sphere | Box | None = None
    fit_rms: float = 0.0


class Hand(Protocol):
    """What placement needs of a robot (``robots.Assembly`` is one)."""

    @property
    def model(self) -> pin.Model: ...
    @property
    def fingertips(self) -> tuple[Fingertip, ...]: ...


def place_object(
    assembly: Hand, q: npt.ArrayLike, fingertips: Sequence[str] | None = None
) -> ObjectPlacement:
    """Place a sphere (fingertip spheres) or a box (pads, or pads and spheres) in the hand at ``q``.

    Args:
        assembly: the robot.
        q: (nq,) configuration.
        fingertips: names of the fingertips to use (default: all of them).

    Raises:
        ShapeError, NonFiniteError: bad ``q``.
        UnknownNameError: a fingertip name is not the assembly's.
        InvalidValueError: the robot has no fingertips, a repeated fingertip, fewer than
            2 fingertips (other than one rigid attachment), a rigid attachment with
            others, or no sensible object (degenerate or open hand: see the module docstring).
    """
    check_robot("assembly", assembly)
    q = as_array("q", q, (assembly.model.nq,))
    if fingertips is not None and (
        isinstance(fingertips, str) or not hasattr(fingertips, "__iter__")
    ):
        raise InvalidValueError("fingertips", fingertips, "a sequence of fingertip names or None")
    if not assembly.fingertips:
        label = getattr(assembly, "name", "the robot")
        raise InvalidValueError(
            f"fingertips of {label!r}",
            (),
            "at least 2 fingertips to place the object: add [[fingertips]] to its spec "
            "(statics robot describe lists the candidate frames), or give the object",
        )
    names = [tip.name for tip in assembly.fingertips] if fingertips is None else list(fingertips)
    if len(set(names)) != len(names):
        raise InvalidValueError("fingertips", names, "each fingertip at most once")
    by_name = {tip.name: tip for tip in assembly.fingertips}
    for name in names:
        if name not in by_name:
            raise UnknownNameError("fingertip", name, list(by_name))
    tips = [by_name[name] for name in names]
    attached = [tip.name for tip in tips if tip.kind is ContactKind.RIGID]
    if attached and len(tips) > 1:
        raise InvalidValueError(
            "fingertips", names, f"a rigid attachment ({attached[0]!r}) alone, or no rigid one"
        )
    if not attached and len(names) < 2:
        raise InvalidValueError("number of fingertips", len(names), "at least 2")
    data = thread_data(assembly.model)
    pin.framesForwardKinematics(assembly.model, data, q)
    oMf = data.oMf
    wMf = np.array([oMf[tip.frame_id].homogeneous for tip in tips])
    if attached:
        return place_attached(tips[0], wMf[0])
    if all(tip.kind is ContactKind.SPHERE for tip in tips):
        return place_sphere(tips, wMf)
    return place_box(tips, wMf)


def placed_contacts(
    tips: Sequence[Fingertip],
    wMf: np.ndarray,
    wRc: np.ndarray,
    wpc: np.ndarray,
    oRc: np.ndarray,
    opc: np.ndarray,
) -> tuple[PlacedContact, ...]:
    """The contacts with world frames ``wRc`` (k, 3, 3) at ``wpc`` (k, 3), and object
    frames ``oMc = (oRc, opc)``, on fingertips at ``wMf`` (k, 4, 4).

    A contact lies on its fingertip (radius r, 0 for a pad) along the inward normal,
    ``wpc = wpf + r z_c``, so ``fMc = wMf^-1 wMc`` is ``fRc = wRf^T wRc`` and
    ``fpc = r fRc e_z``. ``wRc`` and ``wpc`` must be fresh: they become read-only,
    and each contact's ``n_world`` and ``p_world`` are views of them. The poses,
    products of orthonormal frames, are stored as :class:`ValidPose` (copied, not
    validated again).
    """
    fRc = wMf[:, :3, :3].transpose(0, 2, 1) @ wRc
    fpc = np.array([tip.radius for tip in tips])[:, None] * fRc[:, :, 2]
    freeze(wRc, wpc)
    return tuple(
        [
            PlacedContact(
                frame=tip.frame,
                frame_id=tip.frame_id,
                fMc=ValidPose(fR, fp),
                name=tip.name,
                p_world=p,
                n_world=n,
                oMc=ValidPose(oR, op),
            )
            for tip, p, n, fR, fp, oR, op in zip(tips, wpc, wRc[:, :, 2], fRc, fpc, oRc, opc)
        ]
    )


def place_attached(tip: Fingertip, wMf: np.ndarray) -> ObjectPlacement:
    """The payload bolted at a rigid attachment's frame (pose ``wMf`` (4, 4)): the object
    frame is that frame, its one contact the frame itself (``fMc`` the identity)."""
    wRc, wpc = wMf[None, :3, :3].copy(), wMf[None, :3, 3].copy()
    contacts = placed_contacts([tip], wMf[None], wRc, wpc, np.eye(3)[None], np.zeros((1, 3)))
    return ObjectPlacement(
        wMo=ValidPose(wMf[:3, :3], wMf[:3, 3]),
        contacts=contacts,
        description=f"payload at {tip.frame}",
        attached=True,
    )


def place_sphere(tips: Sequence[Fingertip], wMf: np.ndarray) -> ObjectPlacement:
    """The sphere touched by fingertip spheres at world poses ``wMf`` (k, 4, 4) (see the module
    docstring)."""
    radii = {tip.radius for tip in tips}
    if len(radii) != 1:
        raise InvalidValueError("fingertip radii", sorted(radii), "all fingertips the same radius")
    tip_centres = wMf[:, :3, 3]
    centre, rho, rms = sphere_through(tip_centres)
    radius = object_sphere_radius(rho, rms, radii.pop(), span(tip_centres))
    inward = centre - tip_centres
    inward /= np.sqrt((inward * inward).sum(axis=1, keepdims=True))
    wRc = unit_tangent_frames(inward)  # = oRc: the object frame is parallel to the world's
    opc = -radius * inward
    contacts = placed_contacts(tips, wMf, wRc, centre + opc, wRc, opc)
    return ObjectPlacement(
        wMo=ValidPose(_AXES, centre),
        contacts=contacts,
        description=f"sphere r = {1e3 * radius:.1f} mm",
        shape=Sphere(radius),
        fit_rms=rms,
    )


def place_box(tips: Sequence[Fingertip], wMf: np.ndarray) -> ObjectPlacement:
    """The box between opposed pads (and spheres) at world poses ``wMf`` (k, 4, 4) (see the
    module docstring).

    The object frame has the axes of the first pad's frame: z along its normal n
    (from the face it touches to the opposite one), x and y along its face. The
    fingertips are placed in those axes, about the first pad's centre. Only pads
    facing each other (squeezing) are placed: pads facing away from each other
    would hold a hollow object from inside (a ring or a tube), whose shape the pads
    do not fix. Such a grasp can be in force closure
    (:func:`statics.two_soft_finger_closure` reports SPREAD); build its
    :class:`statics.HeldObject` from the object's own geometry instead.
    """
    is_pad = np.array([tip.kind is ContactKind.PAD for tip in tips])
    positions = wMf[:, :3, 3]
    first = int(is_pad.argmax())
    wRo = wMf[first, :3, :3].copy()
    in_box = wRo.T @ wMf[:, :3]  # the fingertip frames in the box axes
    oRf = in_box[:, :, :3]
    local = in_box[:, :, 3] - in_box[first, :, 3]  # fingertip centres, about the first pad's
    side = face_sides(is_pad, oRf[:, 2, 2], local[:, 2])
    inward = np.where(side, -1.0, 1.0)  # the inward normal is inward * n
    lift = np.array([tip.radius for tip in tips]) * inward
    low, high, rms = box_faces(side, local[:, 2] + lift, span(positions))
    offset = local[:, :2].sum(axis=0) / len(tips)
    middle = np.array([offset[0], offset[1], (low + high) / 2.0])  # the box centre, local
    opc = local - middle  # contact points in the object frame
    opc[:, 2] += lift
    size = box_size(tips, oRf, opc, high - low)
    wRc, oRc = box_contact_frames(is_pad, wMf, wRo, oRf, inward)
    points = positions + lift[:, None] * wRo[:, 2]
    contacts = placed_contacts(tips, wMf, wRc, points, oRc, opc)
    return ObjectPlacement(
        wMo=ValidPose(wRo, positions[first] + wRo @ middle),
        contacts=contacts,
        description=box_description(size),
        shape=Box(size),
        fit_rms=rms,
    )


def face_sides(is_pad: np.ndarray, along: np.ndarray, heights: np.ndarray) -> np.ndarray:
    """Which face of the box each fingertip touches (k,): 0 the first pad's, 1 the
    opposite one. ``along`` (k,) is each fingertip's normal . n and ``heights`` (k,) its
    centre along n; a pad is on the face it pushes from, a sphere on the face nearer its
    centre (the far one when only the first pad's face has pads).

    Raises:
        InvalidValueError: a pad's normal is not along +-n within :data:`PAD_ALIGNMENT`.
    """
    pad_along = along[is_pad]
    if np.abs(pad_along).min() < math.cos(PAD_ALIGNMENT):
        raise InvalidValueError(
            "pad normals . first pad normal",
            pad_along,
            f"+-1 within {np.rad2deg(PAD_ALIGNMENT):g} degrees (pads on two opposed faces)",
        )
    side = np.zeros(len(is_pad), dtype=int)
    side[is_pad] = pad_along < 0.0
    if not is_pad.all():
        pad_sides = side[is_pad]
        counts = np.bincount(pad_sides, minlength=2)
        if counts[1]:
            pad_faces = np.bincount(pad_sides, weights=heights[is_pad], minlength=2) / counts
            centres = heights[~is_pad]
            side[~is_pad] = np.abs(centres - pad_faces[1]) < np.abs(centres - pad_faces[0])
        else:
            side[~is_pad] = 1
    return side


def box_faces(
    side: np.ndarray, heights: np.ndarray, hand_span: float
) -> tuple[float, float, float]:
    """The heights along n [m] of the two faces (the mean height of the contact points
    on each, ``heights`` (k,) on faces ``side`` (k,)) and the rms of the contact points'
    distances from their face [m], with ``hand_span`` the fingertips' :func:`span`.

    Raises:
        InvalidValueError: a face has no fingertip, the faces do not face each other
            (an inside grasp), or the box is not one the hand holds
            (:func:`robots.fitting.check_size`, :func:`robots.fitting.check_fit`).
    """
    counts = np.bincount(side, minlength=2)
    if not counts.all():
        raise InvalidValueError("fingertips on the box's faces", side.tolist(), "both faces")
    faces = np.bincount(side, weights=heights, minlength=2) / counts
    low, high = faces.tolist()
    gap = high - low
    if gap <= 0.0:
        raise InvalidValueError(
            "gap between the pads [m]",
            gap,
            "> 0 (pads facing each other); pads facing away from each other make an "
            "inside grasp, for which place_box has no object to place",
        )
    check_size(gap, "gap between the faces [m]", hand_span)
    residuals = heights - faces[side]
    rms = math.sqrt(residuals @ residuals / len(heights))
    check_fit(rms, gap / 2.0)
    return low, high, rms


def box_size(tips: Sequence[Fingertip], oRf: np.ndarray, opc: np.ndarray, gap: float) -> np.ndarray:
    """The box's edges (3,) [m], read-only: z the ``gap``, x and y covering the contact
    points ``opc`` (k, 3) and the pads about them (fingertip axes ``oRf`` (k, 3, 3)), and
    at least the gap."""
    half = np.array([(0.0, 0.0) if tip.pad_size is None else tip.pad_size for tip in tips]) / 2.0
    extents = np.abs(oRf[:, :2, :2] * half[:, None, :]).sum(axis=2)
    x_size, y_size = (2.0 * (np.abs(opc[:, :2]) + extents).max(axis=0)).tolist()
    size = np.array([max(x_size, gap), max(y_size, gap), gap])
    freeze(size)
    return size


def box_contact_frames(
    is_pad: np.ndarray, wMf: np.ndarray, wRo: np.ndarray, oRf: np.ndarray, inward: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The contact frames in the world and in the box (k, 3, 3 each, fresh): a pad's is its
    own frame, a sphere's has z along ``inward * n`` (:func:`unit_tangent_frames`)."""
    wRc, oRc = wMf[:, :3, :3].copy(), oRf.copy()
    if not is_pad.all():
        wRc[~is_pad] = unit_tangent_frames(inward[~is_pad, None] * wRo[:, 2])
        oRc[~is_pad] = wRo.T @ wRc[~is_pad]
    return wRc, oRc


def box_description(size: np.ndarray) -> str:
    """``"cube 40.0 mm"`` when the x and y edges exceed the gap ``size[2]`` by at most
    ``CUBE_ATOL + CUBE_RTOL * gap``, else ``"box X x Y x Z mm"``."""
    gap = size[2]
    cube = max(size[0], size[1]) - gap <= CUBE_ATOL + CUBE_RTOL * gap
    sizes = f"{1e3 * gap:.1f}" if cube else " x ".join(f"{1e3 * s:.1f}" for s in size)
    return f"{'cube' if cube else 'box'} {sizes} mm"
