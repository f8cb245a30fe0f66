"""Arm configurations sampled within the joint limits, self-collisions left out (coal).

The joints sampled move uniformly within ``model.lowerPositionLimit`` and
``upperPositionLimit``; the others (the hand, at its grasp) keep their
values. A sample is dropped when two collision geometries of the robot touch
(``pin.computeCollisions``), except pairs on the same or adjacent links, and
pairs that already touch at the base configuration (their contact does not
come from the sampled joints: a hand closed on its grasp).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from statics.exceptions import InvalidValueError, UnknownNameError
from statics.validation import as_array, read_only


@dataclass(frozen=True, eq=False)
class Samples:
    """Collision-free configurations (N, nq) and how many draws it took."""

    Q: np.ndarray
    joints: tuple[str, ...]
    drawn: int
    in_collision: int


def self_collision_model(
    model: pin.Model, collision_model: pin.GeometryModel, q_base: np.ndarray
) -> pin.GeometryModel:
    """A copy of ``collision_model`` with every pair of geometries on links that are neither
    the same nor adjacent, and that are apart at ``q_base``."""
    geometry = collision_model.copy()
    geometry.removeAllCollisionPairs()
    objects = geometry.geometryObjects
    parents = model.parents
    for a in range(len(objects)):
        for b in range(a + 1, len(objects)):
            ja, jb = objects[a].parentJoint, objects[b].parentJoint
            if ja != jb and parents[ja] != jb and parents[jb] != ja:
                geometry.addCollisionPair(pin.CollisionPair(a, b))
    data = geometry.createData()
    pin.computeCollisions(model, model.createData(), geometry, data, q_base, False)
    touching = [k for k, r in enumerate(data.collisionResults) if r.isCollision()]
    for k in reversed(touching):
        geometry.removeCollisionPair(geometry.collisionPairs[k])
    return geometry


def sample_configurations(
    model: pin.Model,
    collision_model: pin.GeometryModel,
    q_base: npt.ArrayLike,
    joints: Sequence[str],
    n: int,
    seed: int = 0,
    max_draws: int | None = None,
) -> Samples:
    """``n`` seeded configurations free of self-collision, ``joints`` drawn within their limits.

    Raises:
        UnknownNameError: a joint not in the model (close matches listed).
        InvalidValueError: ``n < 1``, no joints (the message lists those that could be
            sampled), a joint without finite limits or with more than one coordinate, or
            fewer than ``n`` free samples in ``max_draws`` (default 20 n) draws.
    """
    if n < 1:
        raise InvalidValueError("samples", n, "at least 1")
    if isinstance(joints, str):
        raise InvalidValueError("joints", joints, "a sequence of joint names")
    if not joints:
        raise InvalidValueError(
            "joints", tuple(joints), f"one or more of {', '.join(sampleable_joints(model))}"
        )
    q_base = as_array("q_base", q_base, (model.nq,))
    names = list(model.names)
    indices = []
    for joint in joints:
        if joint not in names:
            raise UnknownNameError("joint", joint, names[1:])
        j = model.getJointId(joint)
        if model.nqs[j] != 1:
            raise InvalidValueError(f"joint {joint!r}", model.nqs[j], "a one-coordinate joint")
        indices.append(model.idx_qs[j])
    lower, upper = model.lowerPositionLimit[indices], model.upperPositionLimit[indices]
    if not (np.isfinite(lower).all() and np.isfinite(upper).all()):
        raise InvalidValueError("joint limits", (lower, upper), "finite limits for every joint")
    geometry = self_collision_model(model, collision_model, q_base)
    data, geometry_data = model.createData(), geometry.createData()
    rng = np.random.default_rng(seed)
    limit = 20 * n if max_draws is None else max_draws
    kept: list[np.ndarray] = []
    drawn = 0
    while len(kept) < n and drawn < limit:
        q = q_base.copy()
        q[indices] = rng.uniform(lower, upper)
        drawn += 1
        if not pin.computeCollisions(model, data, geometry, geometry_data, q, True):
            kept.append(q)
    if len(kept) < n:
        raise InvalidValueError(
            "samples", n, f"at most {len(kept)} collision-free samples in {drawn} draws"
        )
    return Samples(read_only(np.array(kept)), tuple(joints), drawn, drawn - n)


def sampleable_joints(model: pin.Model) -> tuple[str, ...]:
    """The joints :func:`sample_configurations` can sample: one coordinate, finite limits."""
    return tuple(
        model.names[j]
        for j in range(1, model.njoints)
        if model.nqs[j] == 1
        and np.isfinite(model.lowerPositionLimit[model.idx_qs[j]])
        and np.isfinite(model.upperPositionLimit[model.idx_qs[j]])
    )


def arm_joints(model: pin.Model, hand_joint: int) -> tuple[str, ...]:
    """The one-coordinate joints from the root to ``hand_joint`` (the arm carrying the hand)."""
    return tuple(model.names[j] for j in list(model.supports[hand_joint])[1:] if model.nqs[j] == 1)
