"""Placing an object in the hand from the fingertips alone (no collision geometry).

Fingertip spheres (all of one radius r, centres p_i): the object is a sphere
of radius R = rho - r about a centre c with every |p_i - c| = rho:

- 2 tips: c midway between them, rho = |p_1 - p_2| / 2;
- 3 tips: c the centre of the circle through them (in their plane), rho its radius;
- 4 or more: the algebraic least-squares sphere through them (:func:`fit_sphere`).

Each contact lies on the object on the line from c to p_i, its inward
normal pointing from the fingertip to c.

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
:data:`MAX_SPAN_RATIO` times the largest distance between fingertips, and
the fingertips must lie on it within :data:`FIT_TOLERANCE`.

One forward-kinematics pass gives the fingertip poses as one (k, 4, 4) stack;
the fit, the contact frames and their poses in the finger and object frames
are computed for all fingertips at once. What is computed from those poses
(orthonormal frames, fresh arrays) is stored read-only without being validated
again; user input is checked in :func:`place_object` and :func:`fit_sphere`.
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
from statics.exceptions import InvalidValueError, UnknownNameError
from statics.model.contacts import unit_tangent_frames
from statics.scratch import thread_data
from statics.types import FingerContact, HeldObject
from statics.validation import PoseField, as_array, check_robot, frozen_dataclass, trusted

#: A sphere fit needs this many fingertips.
MIN_SPHERE_POINTS = 4
#: Points whose smallest spread (singular value) is below this fraction of the
#: largest are taken as coplanar (or colinear): no unique sphere passes through them.
PLANARITY_TOLERANCE = 1e-6
#: Largest angle [rad] between a pad's normal and the box axis (+-n).
PAD_ALIGNMENT = np.deg2rad(5.0)
#: Largest object diameter (sphere) or gap (box), in units of the largest
#: distance between two fingertips: beyond it the hand is open, not holding.
MAX_SPAN_RATIO = 2.0
#: Largest rms distance [m] of the fingertips from the object's surface, as a
#: fraction of the object's size (radius, or half the gap).
FIT_TOLERANCE = 0.1
#: A box is described as a cube when its x and y sizes exceed its gap by at most
#: ``CUBE_ATOL + CUBE_RTOL * gap`` [m] (``np.allclose``'s tolerances).
CUBE_RTOL, CUBE_ATOL = 1e-5, 1e-8

_AXES = np.eye(3)
_NEXT_LAST, _LAST_NEXT = np.array([1, 2, 0, 2, 0, 1]), np.array([2, 0, 1, 1, 2, 0])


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


def fit_sphere(points: npt.ArrayLike) -> tuple[np.ndarray, float, float]:
    """Algebraic least-squares sphere through ``points`` (k, 3), k >= 4.

    Minimises ``sum_i (2 p_i . c + k - |p_i|^2)^2`` over the centre ``c`` and
    ``k``, with ``R^2 = k + |c|^2`` (the mean of ``|p_i - c|^2``, so never negative).
    Four points fix the sphere through them (:func:`sphere_through_four`, rms 0).
    Otherwise, about the mean m with ``d_i = p_i - m`` (so ``sum_i d_i = 0``, which
    decouples ``k``), ``c = m + D^+ (|d_i|^2 - mean_j |d_j|^2) / 2``: one SVD
    ``D = U S V^T`` of the (k, 3) stack of the ``d_i`` gives both the pseudo-inverse
    ``V S^-1 U^T`` and the spread ``S`` that the planarity test reads.

    Returns:
        centre (3,) [m], radius R [m], rms of ``|p_i - c| - R`` [m].

    Raises:
        ShapeError, NonFiniteError: ``points`` is not a finite (k, 3) array.
        InvalidValueError: fewer than 4 points, or all on one plane or line (smallest
            spread at most :data:`PLANARITY_TOLERANCE` times the largest).
    """
    points = as_array("points", points, (None, 3))
    if len(points) < MIN_SPHERE_POINTS:
        raise InvalidValueError(
            "number of points", len(points), f"at least {MIN_SPHERE_POINTS} for a sphere fit"
        )
    return least_squares_sphere(points)


def least_squares_sphere(points: np.ndarray) -> tuple[np.ndarray, float, float]:
    """:func:`fit_sphere` of a finite (k, 3) array, k >= 4."""
    if len(points) == 4:
        through = sphere_through_four(points)
        if through is not None:
            return through[0], through[1], 0.0
    mean = points.sum(axis=0) / len(points)
    d = points - mean
    U, spread, Vt = np.linalg.svd(d, full_matrices=False)
    if spread[2] <= PLANARITY_TOLERANCE * spread[0]:
        raise InvalidValueError(
            "points",
            points,
            "points not all on one plane or line (through those no sphere is unique); "
            f"spread singular values {spread}",
        )
    half_squares = 0.5 * (d * d).sum(axis=1)
    offset = Vt.T @ ((U.T @ (half_squares - half_squares.sum() / len(points))) / spread)
    squared = ((d - offset) ** 2).sum(axis=1)
    radius = math.sqrt(squared.sum() / len(points))
    residuals = np.sqrt(squared) - radius
    return mean + offset, radius, math.sqrt(residuals @ residuals / len(points))


def sphere_through_four(points: np.ndarray) -> tuple[np.ndarray, float] | None:
    """Centre (3,) and radius of the sphere through four points (4, 3); None unless their
    spread surely passes :func:`fit_sphere`'s planarity test (which then decides).

    With the rows ``e_i = p_i - p_0`` (i = 1, 2, 3) of E, ``2 E (c - p_0) = |e_i|^2`` and
    ``E^-1 = [e_2 x e_3, e_3 x e_1, e_1 x e_2] / det E`` (columns). The scatter
    ``S = D^T D`` of the centred points has ``det S = det(E)^2 / 4`` (Cauchy-Binet)
    and trace ``t = sum_i |e_i|^2 - |sum_i e_i|^2 / 4``; its eigenvalues, the squared
    spreads, have ``s_3^2 / s_1^2 >= 4 det S / t^3`` (``s_1^2 s_2^2 <= t^2 / 4``,
    ``s_1^2 <= t``). So ``det(E)^2 > 2 tol^2 t^3`` passes the test, with a factor 2
    to spare over rounding.
    """
    (ux, uy, uz), (vx, vy, vz), (wx, wy, wz) = (points[1:] - points[0]).tolist()
    ax, ay, az = vy * wz - vz * wy, vz * wx - vx * wz, vx * wy - vy * wx
    bx, by, bz = wy * uz - wz * uy, wz * ux - wx * uz, wx * uy - wy * ux
    cx, cy, cz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
    det = ux * ax + uy * ay + uz * az
    uu, vv, ww = (
        ux * ux + uy * uy + uz * uz,
        vx * vx + vy * vy + vz * vz,
        wx * wx + wy * wy + wz * wz,
    )
    sx, sy, sz = ux + vx + wx, uy + vy + wy, uz + vz + wz
    trace = uu + vv + ww - (sx * sx + sy * sy + sz * sz) / 4.0
    if det * det <= 2.0 * PLANARITY_TOLERANCE**2 * trace**3:
        return None
    scale = 0.5 / det
    offset = (
        scale * (uu * ax + vv * bx + ww * cx),
        scale * (uu * ay + vv * by + ww * cy),
        scale * (uu * az + vv * bz + ww * cz),
    )
    return points[0] + offset, math.sqrt(offset[0] ** 2 + offset[1] ** 2 + offset[2] ** 2)


def fit_object_sphere(
    tip_centres: npt.ArrayLike, tip_radius: float
) -> tuple[np.ndarray, float, float]:
    """The object sphere touched by fingertip spheres of ``tip_radius`` at ``tip_centres``.

    Returns:
        centre (3,) [m], object radius (fitted radius minus ``tip_radius``) [m], fit rms [m].

    Raises:
        InvalidValueError: the fit is degenerate (see :func:`fit_sphere`), the
            sphere is not one the hand holds (larger than :data:`MAX_SPAN_RATIO`
            times the tips' span, or tips off it by more than :data:`FIT_TOLERANCE`
            of its radius: an open hand), or the object radius is not > 0 (the tips
            are closer to the fitted centre than their own radius).
    """
    centre, radius, rms = fit_sphere(tip_centres)
    hand_span = span(np.asarray(tip_centres, dtype=float))
    check_size(2.0 * radius, "fitted sphere diameter [m]", hand_span)
    check_fit(rms, radius)
    object_radius = radius - tip_radius
    if object_radius <= 0.0:
        raise InvalidValueError(
            "object radius",
            object_radius,
            f"> 0: the fingertip centres lie {radius:.4g} m from the fitted centre, "
            f"within the fingertip radius {tip_radius:.4g} m",
        )
    return centre, object_radius, rms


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
        InvalidValueError: a repeated fingertip, fewer than 2 fingertips, or
            no sensible object (degenerate or open hand: see the module docstring).
    """
    check_robot("assembly", assembly)
    q = as_array("q", q, (assembly.model.nq,))
    if fingertips is not None and (
        isinstance(fingertips, str) or not hasattr(fingertips, "__iter__")
    ):
        raise InvalidValueError("fingertips", fingertips, "a sequence of fingertip names or None")
    names = [tip.name for tip in assembly.fingertips] if fingertips is None else list(fingertips)
    if len(set(names)) != len(names):
        raise InvalidValueError("fingertips", names, "each fingertip at most once")
    by_name = {tip.name: tip for tip in assembly.fingertips}
    for name in names:
        if name not in by_name:
            raise UnknownNameError("fingertip", name, list(by_name))
    if len(names) < 2:
        raise InvalidValueError("number of fingertips", len(names), "at least 2")
    tips = [by_name[name] for name in names]
    data = thread_data(assembly.model)
    pin.framesForwardKinematics(assembly.model, data, q)
    oMf = data.oMf
    wMf = np.array([oMf[tip.frame_id].homogeneous for tip in tips])
    if all(tip.kind is ContactKind.SPHERE for tip in tips):
        return place_sphere(tips, wMf)
    return place_box(tips, wMf)


def span(points: np.ndarray) -> float:
    """Largest distance [m] between two of ``points`` (k, 3)."""
    between = points[:, None] - points[None]
    return math.sqrt((between * between).sum(axis=2).max())


def check_size(size: float, what: str, hand_span: float) -> None:
    """Raise unless ``size`` [m] is at most :data:`MAX_SPAN_RATIO` times ``hand_span`` [m],
    the fingertips' :func:`span`."""
    if size > MAX_SPAN_RATIO * hand_span:
        raise InvalidValueError(
            what,
            size,
            f"at most {MAX_SPAN_RATIO:g} x the largest fingertip distance {hand_span:.4g} m: "
            "the fingertips do not enclose an object (is the hand open?)",
        )


def check_fit(rms: float, size: float) -> None:
    """Raise unless the fingertips lie on the object within :data:`FIT_TOLERANCE` of ``size``."""
    if rms > FIT_TOLERANCE * size:
        raise InvalidValueError(
            "fingertip distance from the object surface (rms) [m]",
            rms,
            f"at most {FIT_TOLERANCE:g} x the object size {size:.4g} m: "
            "the fingertips are far from any one surface",
        )


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x b`` of vectors or stacks (..., 3): ``(a x b)_i = a_i+1 b_i+2 - a_i+2 b_i+1``, mod 3."""
    products = a.take(_NEXT_LAST, -1) * b.take(_LAST_NEXT, -1)
    return products[..., :3] - products[..., 3:]


def circle_through(points: np.ndarray) -> tuple[np.ndarray, float]:
    """Centre (3,) and radius of the circle through three points (3, 3).

    With ``u = b - a``, ``v = c - a`` and ``w = u x v`` the centre is
    ``a + (|u|^2 v - |v|^2 u) x w / (2 |w|^2)``.

    Raises:
        InvalidValueError: the points are (nearly) on one line.
    """
    a, b, c = points
    u, v = b - a, c - a
    w = cross(u, v)
    if math.sqrt(w @ w) <= PLANARITY_TOLERANCE * max(u @ u, v @ v):
        raise InvalidValueError("points", points, "three points not on one line")
    offset = cross((u @ u) * v - (v @ v) * u, w) / (2.0 * (w @ w))
    return a + offset, math.sqrt(offset @ offset)


def _read_only(*arrays: np.ndarray) -> None:
    """Make fresh arrays, and so every view of them, read-only."""
    for array in arrays:
        array.setflags(write=False)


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
    ``fpc = r fRc e_z``. The four arrays given must be fresh (they become
    read-only); the poses, products of orthonormal frames, are stored as views
    without validation.
    """
    fRc = wMf[:, :3, :3].transpose(0, 2, 1) @ wRc
    fpc = np.array([tip.radius for tip in tips])[:, None] * fRc[:, :, 2]
    _read_only(wRc, wpc, oRc, opc, fRc, fpc)
    return tuple(
        [
            trusted(
                PlacedContact,
                {
                    "frame": tip.frame,
                    "frame_id": int(tip.frame_id),
                    "name": tip.name,
                    "p_world": p,
                    "n_world": n,
                    "fMc": (fR, fp),
                    "oMc": (oR, op),
                },
            )
            for tip, p, n, fR, fp, oR, op in zip(tips, wpc, wRc[:, :, 2], fRc, fpc, oRc, opc)
        ]
    )


def object_placement(
    wRo: np.ndarray,
    wpo: np.ndarray,
    contacts: tuple[PlacedContact, ...],
    description: str,
    shape: Sphere | Box,
    fit_rms: float,
) -> ObjectPlacement:
    """An :class:`ObjectPlacement` at ``(wRo, wpo)`` (fresh arrays, made read-only, stored
    without validation)."""
    _read_only(wRo, wpo)
    return trusted(
        ObjectPlacement,
        {
            "contacts": contacts,
            "description": description,
            "shape": shape,
            "fit_rms": fit_rms,
            "wMo": (wRo, wpo),
        },
    )


def place_sphere(tips: Sequence[Fingertip], wMf: np.ndarray) -> ObjectPlacement:
    """The sphere touched by fingertip spheres at world poses ``wMf`` (k, 4, 4) (see the module
    docstring)."""
    radii = {tip.radius for tip in tips}
    if len(radii) != 1:
        raise InvalidValueError("fingertip radii", sorted(radii), "all fingertips the same radius")
    tip_radius = radii.pop()
    tip_centres = wMf[:, :3, 3]
    hand_span = span(tip_centres)
    if len(tips) == 2:
        centre, rho, rms = tip_centres.mean(axis=0), hand_span / 2.0, 0.0
    elif len(tips) == 3:
        centre, rho = circle_through(tip_centres)
        rms = 0.0
    else:
        centre, rho, rms = least_squares_sphere(tip_centres)
    radius = rho - tip_radius
    if radius <= 0.0:
        raise InvalidValueError(
            "object radius",
            radius,
            f"> 0: the fingertip centres lie {rho:.4g} m from the centre, "
            f"within the fingertip radius {tip_radius:.4g} m",
        )
    check_size(2.0 * radius, "object diameter [m]", hand_span)
    check_fit(rms, radius)
    inward = centre - tip_centres
    inward /= np.sqrt((inward * inward).sum(axis=1, keepdims=True))
    wRc = unit_tangent_frames(inward)  # = oRc: the object frame is parallel to the world's
    opc = -radius * inward
    contacts = placed_contacts(tips, wMf, wRc, centre + opc, wRc, opc)
    return object_placement(
        _AXES.copy(), centre, contacts, f"sphere r = {1e3 * radius:.1f} mm", Sphere(radius), rms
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
    along = oRf[is_pad, 2, 2]  # each pad's normal . n
    if np.abs(along).min() < math.cos(PAD_ALIGNMENT):
        raise InvalidValueError(
            "pad normals . first pad normal",
            along,
            f"+-1 within {np.rad2deg(PAD_ALIGNMENT):g} degrees (pads on two opposed faces)",
        )
    side = np.zeros(len(tips), dtype=int)  # 0: the face the first pad is on, 1: the opposite one
    side[is_pad] = along < 0.0
    if not is_pad.all():  # a sphere touches the face nearer its centre (the far one if alone)
        pad_sides = side[is_pad]
        counts = np.bincount(pad_sides, minlength=2)
        if counts[1]:
            pad_faces = np.bincount(pad_sides, weights=local[is_pad, 2], minlength=2) / counts
            centres = local[~is_pad, 2]
            side[~is_pad] = np.abs(centres - pad_faces[1]) < np.abs(centres - pad_faces[0])
        else:
            side[~is_pad] = 1
    # Contact points: pad centres, sphere points nearest the face they touch.
    inward = np.where(side, -1.0, 1.0)  # the inward normal is inward * n
    lift = np.array([tip.radius for tip in tips]) * inward
    heights = local[:, 2] + lift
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
    check_size(gap, "gap between the faces [m]", span(positions))
    residuals = heights - faces[side]
    rms = math.sqrt(residuals @ residuals / len(tips))
    check_fit(rms, gap / 2.0)
    middle = (low + high) / 2.0
    offset = local[:, :2].sum(axis=0) / len(tips)
    opc = local - np.array([offset[0], offset[1], middle])  # contact points in the object frame
    opc[:, 2] += lift
    half = np.array([(0.0, 0.0) if tip.pad_size is None else tip.pad_size for tip in tips]) / 2.0
    extents = np.abs(oRf[:, :2, :2] * half[:, None, :]).sum(axis=2)
    x_size, y_size = (2.0 * (np.abs(opc[:, :2]) + extents).max(axis=0)).tolist()
    size = np.array([max(x_size, gap), max(y_size, gap), gap])
    centre = positions[first] + wRo @ np.array([offset[0], offset[1], middle])
    wRc, oRc = wMf[:, :3, :3].copy(), oRf.copy()  # a pad's contact frame is its own frame
    if not is_pad.all():
        wRc[~is_pad] = unit_tangent_frames(inward[~is_pad, None] * wRo[:, 2])
        oRc[~is_pad] = wRo.T @ wRc[~is_pad]
    points = positions + lift[:, None] * wRo[:, 2]
    contacts = placed_contacts(tips, wMf, wRc, points, oRc, opc)
    cube = max(x_size, y_size) - gap <= CUBE_ATOL + CUBE_RTOL * gap
    sizes = f"{1e3 * gap:.1f}" if cube else " x ".join(f"{1e3 * s:.1f}" for s in size)
    _read_only(size)
    return object_placement(
        wRo, centre, contacts, f"{'cube' if cube else 'box'} {sizes} mm", Box(size), rms
    )
