"""Closing the hand on an object: each finger moves until it first touches the object.

Finger k moves along its closing direction ``u_k`` (unit, (nv,), from the
assembly): ``q_k(s) = q_open + s u_k``, ``0 <= s <= s_max``, where ``s_max``
is where the first of its joints reaches a position limit. Its distance to
the object ``d_k(s)`` is the smallest coal signed distance between the
collision geometry the finger moves (every body on its joints) and the
object. The first ``s`` with ``|d_k(s)| <= tolerance`` is found as in
GraspIt's auto-grasp, in two phases:

1. advance (conservative advancement): at ``s`` no point of the finger's
   geometry moves faster than ``v = max_g |v_g + w_g x (c_g - o_g)| + |w_g| r_g``
   per unit s (bounding sphere centre ``c_g``, radius ``r_g`` of geometry g,
   twist ``(v_g, w_g)`` of its joint for ``u_k``), so a step
   ``ds = max(d, stride) / v`` moves the finger by at most ``max(d, stride)``:
   it reaches the object without passing through it;
2. bisect: when a step ends deeper than the tolerance, bisect on ``d_k``
   between the last two values of s until ``|d_k| <= tolerance`` (``d_k`` is
   continuous in s, so this ends).

A rigid fingertip (no closing direction: a fixed jaw, a fork's tine, a palm
pad) stays where it is: its status is ``RIGID`` and its distance the one at
``q_open``; it counts as reaching the object when that distance is within the
tolerance. The fingers move independently (finger-finger collisions are not checked);
the closed configuration is ``q_open + sum_k s_k u_k``, and the contacts are
:func:`statics.geometry.detect_contacts` at it. Fingers only
close (``s >= 0``): an inside grasp, fingers opening inside a ring, is not
searched for here, though its contacts are analysed like any others (in
force closure when they spread apart, :func:`statics.two_soft_finger_closure`).
"""

from __future__ import annotations

import enum
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from robots.assembly import Assembly
from robots.fingertips import Fingertip
from statics.exceptions import InvalidValueError
from statics.geometry import (
    DEFAULT_TOLERANCE,
    ContactDetection,
    RigidObject,
    check_tolerance,
    detect_contacts,
)
from statics.types import HeldObject
from statics.validation import as_array, as_real, check_instance, check_robot, read_only

#: Smallest motion [m] of a conservative-advancement step (guarantees progress).
DEFAULT_STRIDE = 1e-3


class FingerStatus(enum.Enum):
    """Where a finger stopped."""

    REACHED = "reached"  # touches the object: |d| <= tolerance
    AT_LIMIT = "at_limit"  # a joint reached its limit before the finger touched
    BLOCKED = "blocked"  # already deeper in the object than the tolerance at q_open
    RIGID = "rigid"  # cannot close (no closing direction): stayed where it was


class ClosingStatus(enum.Enum):
    """How many fingers reached the object."""

    CLOSED = "closed"  # every finger
    PARTIAL = "partial"  # some
    MISSED = "missed"  # none: the object is out of reach


@dataclass(frozen=True)
class FingerClosing:
    """One finger's motion.

    Attributes:
        name: the fingertip's name.
        status: :class:`FingerStatus`.
        travel: s at the stop [rad or m along the unit closing direction].
        travel_limit: s_max, where a joint limit is reached.
        distance: signed distance [m] of the finger to the object at the stop.
        geometry: the finger's collision geometry nearest to the object there.
        evaluations: number of distance evaluations.
    """

    name: str
    status: FingerStatus
    travel: float
    travel_limit: float
    distance: float
    geometry: str
    evaluations: int


@dataclass(frozen=True, eq=False)
class HandClosing:
    """The hand closed on an object.

    Attributes:
        status: :class:`ClosingStatus`.
        q: (nq,) closed configuration.
        q_open: (nq,) where the fingers started.
        fingers: one :class:`FingerClosing` per fingertip closed.
        detection: the contacts at ``q`` (:func:`statics.geometry.detect_contacts`).
        time: wall time of the closing and the detection [s].
    """

    status: ClosingStatus
    q: np.ndarray
    q_open: np.ndarray
    fingers: tuple[FingerClosing, ...]
    detection: ContactDetection
    time: float

    @property
    def reached(self) -> tuple[str, ...]:
        """Names of the fingers that touch the object: closed onto it, or rigid ones that
        touched it where they stayed (within the detection's tolerance)."""
        return tuple(f.name for f in self.fingers if touches(f, self.detection.tolerance))

    @property
    def stayed(self) -> tuple[str, ...]:
        """Names of the rigid fingers, which cannot close and stayed where they were."""
        return tuple(f.name for f in self.fingers if f.status is FingerStatus.RIGID)

    @property
    def held(self) -> HeldObject:
        """The object and the fingertip contacts, for :func:`statics.torque_budget`."""
        return self.detection.held


def touches(finger: FingerClosing, tolerance: float) -> bool:
    """Whether ``finger`` ended on the object: reached it, or rigid and within ``tolerance``."""
    if finger.status is FingerStatus.RIGID:
        return abs(finger.distance) <= tolerance
    return finger.status is FingerStatus.REACHED


class _Finger:
    """Distance and speed bound of one finger's collision geometry along its closing path
    (a rigid finger's: the geometry of the body its fingertip frame is on)."""

    def __init__(self, assembly: Assembly, tip: Fingertip, obj: RigidObject) -> None:
        self.model = assembly.model
        self.data = self.model.createData()
        self.obj = obj
        self.direction = tip.closing_direction
        moving = {
            joint
            for joint in range(1, self.model.njoints)
            if any(np.any(self._on_joint(j) != 0.0) for j in self.model.supports[joint][1:])
        }
        if not tip.can_close:
            moving = {self.model.frames[tip.frame_id].parentJoint}
        self.geometries = [
            g for g in assembly.collision_model.geometryObjects if g.parentJoint in moving
        ]
        if not self.geometries:
            what = "moved by finger" if tip.can_close else "on the link of rigid finger"
            raise InvalidValueError(f"collision geometry {what} {tip.name!r}", 0, "at least one")
        self.spheres = []
        for geometry in self.geometries:
            bounded = geometry.geometry.clone()
            bounded.computeLocalAABB()
            centre = geometry.placement.act(np.array(bounded.aabb_center))
            self.spheres.append((geometry.parentJoint, centre, float(bounded.aabb_radius)))
        self.evaluations = 0

    def _on_joint(self, joint: int) -> np.ndarray:
        model_joint = self.model.joints[joint]
        return self.direction[model_joint.idx_v : model_joint.idx_v + model_joint.nv]

    def distance(self, q: np.ndarray) -> tuple[float, str]:
        """Smallest signed distance [m] of the finger to the object at q, and which geometry."""
        self.evaluations += 1
        pin.forwardKinematics(self.model, self.data, q)
        return min(
            (
                self.obj.proximity(g.geometry, self.data.oMi[g.parentJoint] * g.placement).distance,
                g.name,
            )
            for g in self.geometries
        )

    def speed(self, q: np.ndarray) -> float:
        """Bound on the speed [m per unit s] of any point of the finger's geometry at q."""
        pin.computeJointJacobians(self.model, self.data, q)
        bound = 0.0
        for joint, centre, radius in self.spheres:
            J = pin.getJointJacobian(self.model, self.data, joint, pin.LOCAL_WORLD_ALIGNED)
            twist = J @ self.direction
            v, w = twist[:3], twist[3:]
            lever = self.data.oMi[joint].rotation @ centre
            bound = max(bound, np.linalg.norm(v + np.cross(w, lever)) + np.linalg.norm(w) * radius)
        return float(bound)


def travel_limit(model: pin.Model, q_open: np.ndarray, direction: np.ndarray) -> float:
    """Largest s with ``q_open + s u`` within the position limits of the joints u moves.

    Raises:
        InvalidValueError: u moves a joint that is not one-dof with nq = 1, a
            joint without finite limits, or one outside its limits at q_open.
    """
    s_max = np.inf
    for joint in model.joints[1:]:
        u = direction[joint.idx_v : joint.idx_v + joint.nv]
        if not np.any(u != 0.0):
            continue
        name = model.names[joint.id]
        if joint.nq != 1 or joint.nv != 1:
            raise InvalidValueError(f"closing joint {name!r}", joint.shortname(), "a 1-dof joint")
        lower = model.lowerPositionLimit[joint.idx_q]
        upper = model.upperPositionLimit[joint.idx_q]
        value = q_open[joint.idx_q]
        if not (np.isfinite(lower) and np.isfinite(upper)):
            raise InvalidValueError(f"limits of {name!r}", (lower, upper), "finite limits")
        if not lower <= value <= upper:
            raise InvalidValueError(f"q_open of {name!r}", value, f"in [{lower}, {upper}]")
        s_max = min(s_max, ((upper if u[0] > 0.0 else lower) - value) / u[0])
    return float(s_max)


def _close_finger(
    finger: _Finger, name: str, q_open: np.ndarray, tolerance: float, stride: float
) -> FingerClosing:
    """Advance then bisect along one finger's closing path (module docstring)."""
    model = finger.model
    s_max = travel_limit(model, q_open, finger.direction) if np.any(finger.direction) else 0.0

    def at(s: float) -> np.ndarray:
        return pin.integrate(model, q_open, s * finger.direction)

    def stop(status: FingerStatus, s: float, d: float, geometry: str) -> FingerClosing:
        return FingerClosing(name, status, s, s_max, d, geometry, finger.evaluations)

    s_lo = 0.0
    d_lo, g_lo = finger.distance(q_open)
    if not np.any(finger.direction != 0.0):
        return stop(FingerStatus.RIGID, s_lo, d_lo, g_lo)
    if d_lo < -tolerance:
        return stop(FingerStatus.BLOCKED, s_lo, d_lo, g_lo)
    if d_lo <= tolerance:
        return stop(FingerStatus.REACHED, s_lo, d_lo, g_lo)
    while s_lo < s_max:
        speed = finger.speed(at(s_lo))
        s_hi = s_max if speed == 0.0 else min(s_lo + max(d_lo, stride) / speed, s_max)
        d_hi, g_hi = finger.distance(at(s_hi))
        if abs(d_hi) <= tolerance:
            return stop(FingerStatus.REACHED, s_hi, d_hi, g_hi)
        if d_hi < -tolerance:
            while True:  # d(s_lo) > tol, d(s_hi) < -tol, d continuous: ends
                s_mid = 0.5 * (s_lo + s_hi)
                d_mid, g_mid = finger.distance(at(s_mid))
                if d_mid > tolerance:
                    s_lo = s_mid
                elif d_mid < -tolerance:
                    s_hi = s_mid
                else:
                    return stop(FingerStatus.REACHED, s_mid, d_mid, g_mid)
        s_lo, d_lo, g_lo = s_hi, d_hi, g_hi
    return stop(FingerStatus.AT_LIMIT, s_lo, d_lo, g_lo)


def close_hand(
    assembly: Assembly,
    obj: RigidObject,
    q_open: npt.ArrayLike | None = None,
    *,
    fingertips: Sequence[str] | None = None,
    tolerance: float = DEFAULT_TOLERANCE,
    stride: float = DEFAULT_STRIDE,
) -> HandClosing:
    """Close the fingers from ``q_open`` (default ``assembly.q_open``) until each touches ``obj``.

    Only the fingertips that can close move (:attr:`Fingertip.can_close`); the rigid
    ones stay where they are, with status ``RIGID`` (:attr:`HandClosing.stayed`).

    Args:
        assembly: the robot; each fingertip's ``closing_direction`` is its path.
        obj: the object, placed in the world.
        q_open: (nq,) start configuration.
        fingertips: names of the fingers to close (default all); the others stay.
        tolerance: [m] a finger stops at ``|d| <= tolerance``; also the
            tolerance of the contact detection at the closed configuration.
        stride: [m] smallest motion of an advancement step.

    An object out of reach is an answer (``MISSED``, no contacts), not an error.

    Raises:
        ShapeError, NonFiniteError: bad ``q_open``.
        UnknownNameError: a fingertip name is not the assembly's.
        InvalidValueError: no or repeated fingertips, bad tolerance or stride, or a
            closing joint without finite limits or outside them at ``q_open``.
    """
    start = time.perf_counter()
    check_robot("assembly", assembly)
    check_instance("assembly", assembly, Assembly, "a robots.Assembly (robots.load(name))")
    check_instance("obj", obj, RigidObject, "a statics.RigidObject placed in the world")
    if fingertips is not None and (
        isinstance(fingertips, str) or not hasattr(fingertips, "__iter__")
    ):
        raise InvalidValueError("fingertips", fingertips, "a sequence of fingertip names or None")
    model = assembly.model
    q_open = read_only(
        assembly.q_open if q_open is None else as_array("q_open", q_open, (model.nq,))
    )
    tolerance = check_tolerance(tolerance)
    stride = as_real("stride", stride, "a finite length > 0 [m]")
    if stride <= 0.0:
        raise InvalidValueError("stride", stride, "a finite length > 0 [m]")
    names = [tip.name for tip in assembly.fingertips] if fingertips is None else list(fingertips)
    if not assembly.fingertips:
        raise InvalidValueError(
            f"fingertips of {assembly.name!r}",
            (),
            "at least one fingertip to close: add [[fingertips]] to its spec "
            "(statics robot describe lists the candidate frames)",
        )
    if not names or len(set(names)) != len(names):
        raise InvalidValueError("fingertips", names, "one or more fingertips, each at most once")
    tips = [assembly.fingertip(name) for name in names]
    fingers = tuple(
        _close_finger(_Finger(assembly, tip, obj), tip.name, q_open, tolerance, stride)
        for tip in tips
    )
    motion = sum(
        (f.travel * tip.closing_direction for f, tip in zip(fingers, tips)), np.zeros(model.nv)
    )
    q = read_only(pin.integrate(model, q_open, motion))
    detection = detect_contacts(assembly, q, obj, tolerance=tolerance)
    reached = sum(touches(f, tolerance) for f in fingers)
    if reached == len(fingers):
        status = ClosingStatus.CLOSED
    elif reached:
        status = ClosingStatus.PARTIAL
    else:
        status = ClosingStatus.MISSED
    return HandClosing(status, q, q_open, fingers, detection, time.perf_counter() - start)
