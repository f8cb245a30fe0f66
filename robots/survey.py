"""What a model offers a spec: the frames that could be fingertips, the arm's end frame,
and the collision geometry of each link, read from the Pinocchio model alone.

A *leaf* link is a body frame below which no other body frame hangs (the end of
a chain), not fixed to the world. A fingertip candidate is a leaf link, or a link
carrying a collision sphere (the Allegro's ``link_3.0_tip``). Its joints are the
one-dof joints that move it and no other candidate (root to tip): for a hand,
the finger's own joints.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import coal
import pinocchio as pin

#: Names (or parts of names) of an arm's end frame, most likely first.
END_FRAME_NAMES = ("tool0", "tcp", "flange", "end_effector", "tool", "ee")


@dataclass(frozen=True)
class FingertipCandidate:
    """A frame that could carry a fingertip.

    Attributes:
        frame: the body frame's name.
        reason: why it is a candidate (a collision sphere, or the end of a chain).
        radius: radius [m] of the collision sphere on it, or None.
        centre: that sphere's centre in the frame [m] (3,), or None.
        joints: the one-dof joints that move it and no other candidate, root to tip.
    """

    frame: str
    reason: str
    radius: float | None
    centre: tuple[float, float, float] | None
    joints: tuple[str, ...]


def leaf_links(model: pin.Model) -> list[int]:
    """Indices of the body frames with no body frame below them, not fixed to the world."""
    bodies = [i for i, f in enumerate(model.frames) if f.type == pin.FrameType.BODY]
    above: set[int] = set()
    for i in bodies:
        parent = model.frames[i].parentFrame
        while parent != 0 and parent not in above:
            above.add(parent)
            parent = model.frames[parent].parentFrame
    return [i for i in bodies if i not in above and model.frames[i].parentJoint != 0]


def spheres_on(model: pin.Model, collision_model: pin.GeometryModel, fid: int) -> list:
    """``(radius, centre in the frame)`` of the collision spheres attached to frame ``fid``."""
    frame = model.frames[fid]
    return [
        (float(g.geometry.radius), frame.placement.actInv(g.placement).translation.copy())
        for g in collision_model.geometryObjects
        if g.parentFrame == fid and isinstance(g.geometry, coal.Sphere)
    ]


def own_joints(model: pin.Model, fid: int, others: Sequence[int]) -> tuple[str, ...]:
    """The one-dof joints supporting frame ``fid`` below the deepest joint that also
    supports a frame of ``others``."""
    chain = list(model.supports[model.frames[fid].parentJoint])[1:]
    shared = set()
    for other in others:
        shared.update(list(model.supports[model.frames[other].parentJoint])[1:])
    start = max((k + 1 for k, j in enumerate(chain) if j in shared), default=0)
    return tuple(model.names[j] for j in chain[start:] if model.joints[j].nv == 1)


def fingertip_candidates(
    model: pin.Model, collision_model: pin.GeometryModel
) -> tuple[FingertipCandidate, ...]:
    """The leaf links and the links with a collision sphere, in frame order (see the
    module docstring)."""
    leaves = set(leaf_links(model))
    with_spheres = {
        g.parentFrame
        for g in collision_model.geometryObjects
        if isinstance(g.geometry, coal.Sphere) and model.frames[g.parentFrame].parentJoint != 0
    }
    frames = sorted(leaves | with_spheres)
    candidates = []
    for fid in frames:
        spheres = spheres_on(model, collision_model, fid)
        radius: float | None = None
        centre: tuple[float, float, float] | None = None
        if spheres:
            x, y, z = (float(c) for c in spheres[0][1])
            radius, centre = spheres[0][0], (x, y, z)
        reason = (
            f"collision sphere r = {1e3 * radius:g} mm"
            if radius is not None
            else "end of a chain (no collision sphere: a pad?)"
        )
        others = [f for f in frames if f != fid]
        candidates.append(
            FingertipCandidate(
                model.frames[fid].name, reason, radius, centre, own_joints(model, fid, others)
            )
        )
    return tuple(candidates)


def end_frame(model: pin.Model) -> str:
    """The arm's end frame, where a hand is mounted: a leaf link named like one of
    :data:`END_FRAME_NAMES` (in that order), else the leaf deepest in the chain."""
    leaves = leaf_links(model) or [model.nframes - 1]
    for name in END_FRAME_NAMES:
        for fid in leaves:
            if name in model.frames[fid].name:
                return model.frames[fid].name
    return model.frames[
        max(leaves, key=lambda f: len(model.supports[model.frames[f].parentJoint]))
    ].name


def shape_text(geometry: coal.CollisionGeometry) -> str:
    """One line describing a coal shape, sizes full (not half) [mm]."""
    if isinstance(geometry, coal.Sphere):
        return f"sphere r = {1e3 * geometry.radius:.4g} mm"
    if isinstance(geometry, coal.Box):
        size = " x ".join(f"{2e3 * h:.4g}" for h in geometry.halfSide)
        return f"box {size} mm"
    if isinstance(geometry, (coal.Cylinder, coal.Capsule)):
        kind = type(geometry).__name__.lower()
        return (
            f"{kind} r = {1e3 * geometry.radius:.4g} mm, length {2e3 * geometry.halfLength:.4g} mm"
        )
    vertices = getattr(geometry, "num_vertices", None) or getattr(geometry, "num_points", None)
    return "mesh" if vertices is None else f"mesh ({vertices} vertices)"


def link_geometries(
    model: pin.Model, collision_model: pin.GeometryModel
) -> list[tuple[str, str, str]]:
    """``(link, geometry name, shape)`` of every collision geometry, in model order, the
    link being the geometry's parent frame."""
    return [
        (model.frames[g.parentFrame].name, g.name, shape_text(g.geometry))
        for g in collision_model.geometryObjects
    ]
