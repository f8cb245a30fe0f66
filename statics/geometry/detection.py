"""The contacts a robot's collision geometry makes with a rigid object.

For each collision geometry g of the robot at q, coal's signed distance to the
object, ``d = min |x_g - x_o|`` when apart, minus the penetration depth when
they overlap (GJK/EPA), with the witness points ``p_g`` (on g) and ``p_o`` (on
the object) and the unit normal ``n`` from g to the object (coal's "from o1
to o2"). The pair is a contact when ``d <= tolerance``. Its contact frame c
has z along ``n`` (the inward normal, into the object), x and y from
:func:`statics.model.contacts.tangent_frames`, and its origin on the object
surface: the centroid of coal's contact patch (the middle of the overlap of
two flat faces, ``p_o`` on a curved surface), or ``p_o`` for a robot mesh. A
geometry on the same rigid body (parent joint) as a fingertip frame belongs
to that fingertip and its contact frame is fixed to the fingertip frame
(``fMc``); any other geometry (palm, phalanges, arm links) gives a *link
contact* fixed to its own parent frame.

Distances are coal's (see :mod:`statics.geometry.objects`): exact to GJK's
tolerance between shapes, approximate penetration depths on robot meshes.
"""

from __future__ import annotations

import enum
import time
import types
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import coal
import numpy as np
import numpy.typing as npt
import pinocchio as pin

from statics.exceptions import InvalidValueError
from statics.geometry.objects import Proximity, RigidObject, check_positive
from statics.model.contacts import tangent_frames
from statics.types import FingerContact, FingertipLike, HandLike, HeldObject
from statics.validation import (
    PoseField,
    as_array,
    check_instance,
    check_robot,
    frozen_dataclass,
    read_only,
)

#: Default contact tolerance [m]: a pair within 0.1 mm (gap or penetration) is a contact.
DEFAULT_TOLERANCE = 1e-4


class ContactStatus(enum.Enum):
    """How a detected contact sits against the object."""

    TOUCHING = "touching"  # |d| <= tolerance
    PENETRATING = "penetrating"  # d < -tolerance: deeper into the object than the tolerance


@frozen_dataclass(eq=False, kw_only=True)
class DetectedContact(FingerContact):
    """A contact found between a robot geometry and the object (a :class:`FingerContact`).

    Attributes:
        frame, frame_id, fMc, name: as in :class:`statics.FingerContact`. A
            fingertip contact is fixed to the fingertip frame and named after the
            fingertip; a link contact to the geometry's parent frame, named after it.
        on_fingertip: True for a fingertip contact, False for a link contact.
        geometry: name of the robot collision geometry.
        link: name of the frame that geometry is attached to.
        distance: signed distance [m] (> 0 gap, < 0 penetration).
        status: :class:`ContactStatus`.
        p_world: (3,) contact point on the object surface, world [m].
        n_world: (3,) unit inward normal, world.
        oMc: contact frame in the object frame.
    """

    on_fingertip: bool
    geometry: str
    link: str
    distance: float
    status: ContactStatus
    p_world: np.ndarray
    n_world: np.ndarray
    oMc: PoseField = PoseField()


class DetectionStatus(enum.Enum):
    """What the robot's geometry does with the object."""

    CONTACT = "contact"  # fingertip contacts only, none deeper than the tolerance
    LINK_CONTACT = "link_contact"  # also links that are not fingertips touch (palm...)
    PENETRATION = "penetration"  # some geometry is deeper in the object than the tolerance
    NO_CONTACT = "no_contact"  # nothing within the tolerance


@dataclass(frozen=True, eq=False)
class ContactDetection:
    """The contacts between a robot at q and an object.

    Attributes:
        status: :class:`DetectionStatus`.
        object: the :class:`RigidObject`.
        q: (nq,) configuration.
        contacts: fingertip contacts, in the order of the fingertips.
        link_contacts: contacts with geometry on no fingertip's body (palm,
            phalanges, arm), in the collision model's order.
        distances: fingertip name -> smallest signed distance [m] of its body's
            geometry to the object (also for fingertips not in contact).
        tolerance: [m].
        time: wall time of the detection [s].
    """

    status: DetectionStatus
    object: RigidObject
    q: np.ndarray
    contacts: tuple[DetectedContact, ...]
    link_contacts: tuple[DetectedContact, ...]
    distances: Mapping[str, float]
    tolerance: float
    time: float

    @property
    def held(self) -> HeldObject:
        """The object and its fingertip contacts, for :func:`statics.torque_budget`."""
        return HeldObject(self.object.wMo, self.contacts, self.object.description)

    @property
    def held_with_links(self) -> HeldObject:
        """As :attr:`held`, with the link contacts too (each pushing on its own link)."""
        contacts = self.contacts + self.link_contacts
        return HeldObject(self.object.wMo, contacts, self.object.description)


def check_tolerance(tolerance: float) -> float:
    """``tolerance`` as a float; :class:`InvalidValueError` unless finite and > 0 [m]."""
    return check_positive("tolerance", tolerance)


def fingertip_of_joint(
    model: pin.Model, fingertips: Sequence[FingertipLike]
) -> dict[int, FingertipLike]:
    """Joint index -> the fingertip whose frame is on that joint's body.

    Raises:
        InvalidValueError: a fingertip's ``frame_id`` does not name its ``frame``.
    """
    owners: dict[int, FingertipLike] = {}
    for tip in fingertips:
        if not 0 <= tip.frame_id < model.nframes or model.frames[tip.frame_id].name != tip.frame:
            raise InvalidValueError(
                f"fingertip {tip.name!r} frame_id", tip.frame_id, f"the index of {tip.frame!r}"
            )
        owners.setdefault(model.frames[tip.frame_id].parentJoint, tip)
    return owners


def detect_contacts(
    robot: HandLike,
    q: npt.ArrayLike,
    obj: RigidObject,
    *,
    tolerance: float = DEFAULT_TOLERANCE,
) -> ContactDetection:
    """Contacts between the robot's collision geometry at ``q`` and ``obj``.

    Every geometry of ``robot.collision_model`` is tested: a fingertip's with
    coal's signed distance, any other first with coal's collision test within
    ``tolerance``. A pair at ``d <= tolerance`` [m] (default
    :data:`DEFAULT_TOLERANCE`) is a contact; its point is the centroid of
    coal's contact patch on the object (the middle of a face-on-face contact)
    for shapes, the witness point for meshes. Its normal is coal's for the
    pair moved apart along the normal to a gap of ``tolerance`` (GJK's normal
    of two boxes touching exactly is off by about 1e-5 rad; apart it is exact,
    and moving apart along the normal keeps the same nearest points). See the
    module docstring for the frames. Nothing in reach is an answer
    (``NO_CONTACT``), not an error.

    Raises:
        ShapeError, NonFiniteError: bad ``q``.
        InvalidValueError: bad tolerance or fingertip frame ids.
    """
    start = time.perf_counter()
    geometry_model, q, tolerance = checked_detection_input(robot, q, obj, tolerance)
    model = robot.model
    owners = fingertip_of_joint(model, robot.fingertips)
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    distances = {tip.name: np.inf for tip in robot.fingertips}
    tip_contacts: dict[str, list[DetectedContact]] = {tip.name: [] for tip in robot.fingertips}
    link_contacts: list[DetectedContact] = []
    for geometry in geometry_model.geometryObjects:
        wMg = data.oMi[geometry.parentJoint] * geometry.placement
        tip = owners.get(geometry.parentJoint)
        if tip is None and not obj.collides(geometry.geometry, wMg, tolerance):
            continue
        near = obj.proximity(geometry.geometry, wMg)
        if tip is not None:
            distances[tip.name] = min(distances[tip.name], near.distance)
        if near.distance > tolerance:
            continue
        contact = detected_contact(model, data, geometry, wMg, tip, near, obj, tolerance)
        (link_contacts if tip is None else tip_contacts[tip.name]).append(contact)
    contacts = tuple(c for tip in robot.fingertips for c in tip_contacts[tip.name])
    return ContactDetection(
        status=detection_status(contacts, tuple(link_contacts)),
        object=obj,
        q=q,
        contacts=contacts,
        link_contacts=tuple(link_contacts),
        distances=types.MappingProxyType(distances),
        tolerance=tolerance,
        time=time.perf_counter() - start,
    )


def checked_detection_input(
    robot: HandLike, q: npt.ArrayLike, obj: RigidObject, tolerance: float
) -> tuple[pin.GeometryModel, np.ndarray, float]:
    """The collision model, ``q`` (read-only copy) and tolerance of a detection, checked.

    Raises:
        InvalidValueError: no Pinocchio model or collision model, ``obj`` not a
            :class:`RigidObject`, or a bad tolerance.
        ShapeError, NonFiniteError: bad ``q``.
    """
    model = check_robot("robot", robot)
    check_instance("obj", obj, RigidObject, "a statics.RigidObject placed in the world")
    geometry_model = robot.collision_model
    if not isinstance(geometry_model, pin.GeometryModel):
        raise InvalidValueError("robot.collision_model", geometry_model, "a pin.GeometryModel")
    q = read_only(as_array("q", q, (model.nq,)))
    return geometry_model, q, check_tolerance(tolerance)


def contact_point_normal(
    obj: RigidObject,
    geometry: coal.CollisionGeometry,
    wMg: pin.SE3,
    near: Proximity,
    tolerance: float,
) -> tuple[np.ndarray, np.ndarray]:
    """The contact point (3,) [m] and unit inward normal (3,) in the world of ``geometry``
    at ``wMg`` on ``obj``, where ``near`` is their proximity: the centroid of coal's
    contact patch (shapes) or the witness point (meshes), and coal's normal with the
    pair moved apart to a gap of ``tolerance`` (see :func:`detect_contacts`)."""
    patch = (
        obj.contact_patch(geometry, wMg, 2.0 * tolerance)
        if isinstance(geometry, coal.ShapeBase)
        else np.zeros((0, 3))
    )
    point = patch.mean(axis=0) if len(patch) else near.p_object
    apart = pin.SE3(np.eye(3), (near.distance - tolerance) * near.normal) * wMg
    return point, obj.proximity(geometry, apart).normal


def detected_contact(
    model: pin.Model,
    data: pin.Data,
    geometry: pin.GeometryObject,
    wMg: pin.SE3,
    tip: FingertipLike | None,
    near: Proximity,
    obj: RigidObject,
    tolerance: float,
) -> DetectedContact:
    """The contact of ``geometry`` at ``wMg`` (``data`` at q, frames placed), within
    ``tolerance`` of ``obj`` (``near``): on fingertip ``tip``, or a link contact if None."""
    point, normal = contact_point_normal(obj, geometry.geometry, wMg, near, tolerance)
    wMc = pin.SE3(tangent_frames(normal), point)
    frame_id = geometry.parentFrame if tip is None else tip.frame_id
    frame = model.frames[frame_id].name
    penetrating = near.distance < -tolerance
    return DetectedContact(
        frame=frame,
        frame_id=frame_id,
        fMc=data.oMf[frame_id].actInv(wMc),
        name=frame if tip is None else tip.name,
        on_fingertip=tip is not None,
        geometry=geometry.name,
        link=model.frames[geometry.parentFrame].name,
        distance=near.distance,
        status=ContactStatus.PENETRATING if penetrating else ContactStatus.TOUCHING,
        p_world=read_only(point),
        n_world=normal,
        oMc=obj.wMo.actInv(wMc),
    )


def detection_status(
    contacts: tuple[DetectedContact, ...], link_contacts: tuple[DetectedContact, ...]
) -> DetectionStatus:
    """What fingertip ``contacts`` and ``link_contacts`` say of the grasp: penetration
    first, then link contacts, then fingertip contacts, else no contact."""
    everything = contacts + link_contacts
    if not everything:
        return DetectionStatus.NO_CONTACT
    if any(c.status is ContactStatus.PENETRATING for c in everything):
        return DetectionStatus.PENETRATION
    if link_contacts:
        return DetectionStatus.LINK_CONTACT
    return DetectionStatus.CONTACT
