"""Mounting models on one another: name prefixes, poses, and the names two models share.

A robot is built part by part: the first part is placed in the world (Pinocchio's
``universe``, here also called ``world``) at its pose (:func:`placed`: every joint,
frame and geometry hanging from the world is moved by it), each later one appended
to the world or to a frame of the parts above with ``pin.appendModel``. A part's
``prefix`` is put in front of every joint, frame and geometry name of its model
(the world frame excepted), so that one model can be mounted several times.
"""

from __future__ import annotations

import collections
from collections.abc import Iterator, Sequence

import numpy as np
import pinocchio as pin

from robots.sources import Models

#: Names of the world frame: Pinocchio's, and the one specs use.
WORLD_FRAMES = ("world", "universe")


def placed(models: Models, wMb: pin.SE3) -> Models:
    """``models`` moved by ``wMb`` in the world: the joints, frames and geometries that
    hang from the world (joint 0) placed at ``wMb`` times their placement (``models``
    itself when ``wMb`` is the identity)."""
    if wMb.isIdentity(0.0):
        return models
    moved = models.copy()
    model = moved.model
    for j in range(1, model.njoints):
        if model.parents[j] == 0:
            model.jointPlacements[j] = wMb * model.jointPlacements[j]
    for i in range(1, model.nframes):
        if model.frames[i].parentJoint == 0:
            model.frames[i].placement = wMb * model.frames[i].placement
    for geometry_model in (moved.collision, moved.visual):
        for i in range(geometry_model.ngeoms):
            geometry = geometry_model.geometryObjects[i]
            if geometry.parentJoint == 0:
                geometry.placement = wMb * geometry.placement
    return moved


def prefixed(models: Models, prefix: str) -> Models:
    """``models`` with ``prefix`` in front of every joint, frame and geometry name (the
    universe joint and frame keep theirs); ``models`` itself when ``prefix`` is empty."""
    if not prefix:
        return models
    renamed = models.copy()
    model = renamed.model
    for j in range(1, model.njoints):
        model.names[j] = prefix + model.names[j]
    for i in range(1, model.nframes):
        model.frames[i].name = prefix + model.frames[i].name
    for geometry_model in (renamed.collision, renamed.visual):
        for i in range(geometry_model.ngeoms):
            geometry_model.geometryObjects[i].name = prefix + geometry_model.geometryObjects[i].name
    return renamed


def names(models: Models) -> Iterator[tuple[str, str]]:
    """``(kind, name)`` of every joint, frame and geometry of ``models`` but the universe's."""
    model = models.model
    yield from (("joint", model.names[j]) for j in range(1, model.njoints))
    yield from (("frame", model.frames[i].name) for i in range(1, model.nframes))
    yield from (("collision geometry", g.name) for g in models.collision.geometryObjects)
    yield from (("visual geometry", g.name) for g in models.visual.geometryObjects)


#: Put after a frame name while Pinocchio runs, for frames that share a name with a frame
#: of another type (z1's ``gripperStator`` is a link and a fixed joint): Pinocchio's
#: lookups by name refuse such models.
_SHARED = "\x00shared-name-"


def unshare_frame_names(model: pin.Model) -> None:
    """Rename, in place, each non-body frame whose name another frame also has."""
    counts = collections.Counter(frame.name for frame in model.frames)
    for i in range(model.nframes):
        frame = model.frames[i]
        if counts[frame.name] > 1 and frame.type != pin.FrameType.BODY:
            frame.name = f"{frame.name}{_SHARED}{i}"


def restore_frame_names(model: pin.Model) -> None:
    """Undo :func:`unshare_frame_names` on ``model`` (or on a model built from one)."""
    for i in range(model.nframes):
        frame = model.frames[i]
        if _SHARED in frame.name:
            frame.name = frame.name.split(_SHARED)[0]


def mount(base: Models, part: Models, frame_id: int, pose: pin.SE3) -> Models:
    """``part`` appended to ``base``: its root placed at ``pose`` in ``base``'s frame
    ``frame_id`` (``pin.appendModel``; names must not clash).

    Raises:
        ValueError: Pinocchio's, when it cannot append the models.
    """
    a, b = pin.Model(base.model), pin.Model(part.model)
    unshare_frame_names(a)
    unshare_frame_names(b)
    model, collision = pin.appendModel(a, b, base.collision, part.collision, frame_id, pose)
    _, visual = pin.appendModel(a, b, base.visual, part.visual, frame_id, pose)
    restore_frame_names(model)
    return Models(model, collision, visual)


def reduce(models: Models, joint_ids: Sequence[int], q_ref: np.ndarray) -> Models:
    """``models`` with the joints ``joint_ids`` locked at ``q_ref`` (``pin.buildReducedModel``).

    Raises:
        ValueError: Pinocchio's, when it cannot reduce the model.
    """
    model = pin.Model(models.model)
    unshare_frame_names(model)
    reduced, (collision, visual) = pin.buildReducedModel(
        model, [models.collision, models.visual], list(joint_ids), q_ref
    )
    restore_frame_names(reduced)
    return Models(reduced, collision, visual)
