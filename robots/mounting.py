"""Mounting models on one another: name prefixes, poses, and the names two models share.

A robot is built part by part: the first part is placed in the world (Pinocchio's
``universe``, here also called ``world``) at its pose (:func:`placed`: every joint,
frame and geometry hanging from the world is moved by it), each later one appended
to the world or to a frame of the parts above with ``pin.appendModel``. A part's
``prefix`` is put in front of every joint, frame and geometry name of its model
(the world frame excepted), so that one model can be mounted several times.
"""

from __future__ import annotations

from collections.abc import Iterator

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


def mount(base: Models, part: Models, frame_id: int, pose: pin.SE3) -> Models:
    """``part`` appended to ``base``: its root placed at ``pose`` in ``base``'s frame
    ``frame_id`` (``pin.appendModel``; names must not clash)."""
    model, collision = pin.appendModel(
        base.model, part.model, base.collision, part.collision, frame_id, pose
    )
    _, visual = pin.appendModel(base.model, part.model, base.visual, part.visual, frame_id, pose)
    return Models(model, collision, visual)
