"""Joint torques that hold a robot still while its fingers push on an object.

Finger i applies the wrench ``F_i = [f; tau]`` ON the object, expressed in
its contact frame c_i, and feels ``-F_i``. The motor torques that hold the
robot still at configuration q are

    tau = g(q) + sum_i J_ci(q)^T F_i,

where ``g(q)`` is the generalized gravity and ``J_ci`` the 6 x nv Jacobian,
in ``pin.LOCAL``, of a frame fixed on the finger link and coincident with
c_i: ``V_ci = J_ci dq`` is that frame's twist ``[v; w]`` expressed in c_i.
With c_i at pose ``fMc_i`` in the finger frame f_i (a model frame),

    J_ci = (fMc_i)^-1.toActionMatrix() @ J_fi,

``J_fi`` being the LOCAL Jacobian of f_i. This is the principle of virtual
work: ``tau_grasp . dq = sum_i F_i . (J_ci dq)``. Units: ``F_i`` in [N; N m],
``tau`` in N m for revolute joints and N for prismatic ones, gravity from
``model.gravity``.

Contact forces ``f_i`` in a contact model's basis ``B_i`` (6 x d_i) give
``F_i = B_i f_i``, so ``tau_grasp = T f`` with the (nv, sum d_i) map
``T = [J_c1^T B_1, ..., J_ck^T B_k]`` of :func:`torque_map`.

Pure Pinocchio and numpy: one ``computeJointJacobians`` and one
``updateFramePlacements`` per configuration.
"""

from __future__ import annotations

import dataclasses
import weakref
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from statics.exceptions import InvalidValueError, ShapeError
from statics.validation import as_array, as_int, as_se3, check_instance, freeze


@dataclasses.dataclass(frozen=True, eq=False)
class JointTorques:
    """Joint torques (nv,) in model joint order [N m, or N for prismatic joints].

    Attributes:
        tau_gravity: ``g(q)``, holding the robot against gravity.
        tau_grasp: ``sum_i J_ci^T F_i``, pushing on the object with the ``F_i``.
        tau: ``tau_gravity + tau_grasp``, the total the motors deliver.
    """

    tau_gravity: np.ndarray
    tau_grasp: np.ndarray
    tau: np.ndarray


def _check_contacts(
    model: pin.Model, frame_ids: Sequence[int], fMc: Sequence[pin.SE3 | npt.ArrayLike]
) -> tuple[list[int], list[pin.SE3]]:
    """Validated frame indices and contact placements (same length, ids in range)."""
    check_instance("model", model, pin.Model, "a pin.Model")
    ids = [as_int(f"frame_ids[{i}]", fid, 0) for i, fid in enumerate(frame_ids)]
    if len(fMc) != len(ids):
        raise ShapeError("fMc", (len(fMc),), f"one placement per frame id ({len(ids)})")
    for i, fid in enumerate(ids):
        if not 0 <= fid < model.nframes:
            raise InvalidValueError(f"frame_ids[{i}]", fid, f"0 <= id < {model.nframes}")
    return ids, [as_se3(f"fMc[{i}]", pose) for i, pose in enumerate(fMc)]


def contact_jacobians(
    model: pin.Model,
    data: pin.Data,
    q: npt.ArrayLike,
    frame_ids: Sequence[int],
    fMc: Sequence[pin.SE3 | npt.ArrayLike],
    validate: bool = True,
) -> np.ndarray:
    """LOCAL Jacobians ``J_ci`` (k, 6, nv) of the contact frames at ``q``.

    Args:
        model, data: the robot; ``data`` is overwritten.
        q: (nq,) configuration.
        frame_ids: k model frame indices, each on the finger link of contact i.
        fMc: k poses (``pin.SE3`` or 4x4) of contact frame c_i in frame ``frame_ids[i]``.
        validate: check the inputs; ``False`` only for inputs checked already
            (``q`` a finite (nq,) array, ``fMc`` valid ``pin.SE3``, ids in range).

    Returns:
        ``J[i] = fMc[i].inverse().toActionMatrix() @ J_LOCAL(frame_ids[i])``;
        ``J[i] @ dq`` is the twist ``[v; w]`` of c_i expressed in c_i.

    Raises:
        ShapeError, NonFiniteError: bad ``q`` or mismatched lengths.
        InvalidValueError: a frame index out of range.
        InvalidRotationError: a placement whose rotation is not a rotation.
    """
    if validate:
        q = as_array("q", q, (model.nq,))
        ids, placements = _check_contacts(model, frame_ids, fMc)
    else:
        ids, placements = list(frame_ids), list(fMc)
    if not ids:
        return np.zeros((0, 6, model.nv))
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    J_local = np.array([pin.getFrameJacobian(model, data, fid, pin.LOCAL) for fid in ids])
    cXf = np.array([pose.inverse().toActionMatrix() for pose in placements])
    return cXf @ J_local


def joint_torques(
    model: pin.Model,
    data: pin.Data,
    q: npt.ArrayLike,
    frame_ids: Sequence[int],
    fMc: Sequence[pin.SE3 | npt.ArrayLike],
    wrenches_c: npt.ArrayLike,
) -> JointTorques:
    """Torques ``tau = g(q) + sum_i J_ci^T F_i`` holding the robot still.

    Args:
        model, data, q, frame_ids, fMc: as in :func:`contact_jacobians` (k >= 0 contacts).
        wrenches_c: (k, 6) wrenches ``F_i = [f; tau]`` [N; N m] that finger i
            applies ON the object, expressed in contact frame c_i.

    Raises:
        ShapeError, NonFiniteError: bad shapes or NaN/inf entries.
        InvalidValueError, InvalidRotationError: as in :func:`contact_jacobians`.
    """
    check_instance("model", model, pin.Model, "a pin.Model")
    check_instance("data", data, pin.Data, "a pin.Data of the model")
    q = as_array("q", q, (model.nq,))
    wrenches_c = as_array("wrenches_c", wrenches_c, (len(frame_ids), 6))
    J_c = contact_jacobians(model, data, q, frame_ids, fMc)
    tau_gravity = pin.computeGeneralizedGravity(model, data, q)
    tau_grasp = np.einsum("kij,ki->j", J_c, wrenches_c)
    tau_gravity = tau_gravity.copy()
    tau = tau_gravity + tau_grasp
    freeze(tau_gravity, tau_grasp, tau)
    return JointTorques(tau_gravity=tau_gravity, tau_grasp=tau_grasp, tau=tau)


def torque_map(
    model: pin.Model,
    data: pin.Data,
    q: npt.ArrayLike,
    frame_ids: Sequence[int],
    fMc: Sequence[pin.SE3 | npt.ArrayLike],
    bases: Sequence[npt.ArrayLike],
    validate: bool = True,
) -> np.ndarray:
    """Linear map T (nv, sum d_i) from stacked contact forces f to ``tau_grasp = T f``.

    Args:
        model, data, q, frame_ids, fMc, validate: as in :func:`contact_jacobians`.
        bases: k contact bases ``B_i`` (6, d_i), ``F_i = B_i f_i`` (e.g. the
            column e_z for a frictionless contact; e_x, e_y, e_z for a point
            contact with friction; those and e_{m_z} for a soft finger).

    Returns:
        ``T = [J_c1^T B_1, ..., J_ck^T B_k]``; columns ordered as the stacked
        ``f = [f_1; ...; f_k]``.

    Raises:
        ShapeError, NonFiniteError: a basis is not a finite (6, d) array, or
            the number of bases is not k.
        InvalidValueError, InvalidRotationError: as in :func:`contact_jacobians`.
    """
    if len(bases) != len(frame_ids):
        raise ShapeError("bases", (len(bases),), f"one basis per contact ({len(frame_ids)})")
    if validate:
        q = as_array("q", q, (model.nq,))
        ids, placements = _check_contacts(model, frame_ids, fMc)
        bases = [as_array(f"bases[{i}]", basis, (6, None)) for i, basis in enumerate(bases)]
    else:
        ids, placements = list(frame_ids), list(fMc)
    frames = ContactFrames.on(model, ids, placements, [np.asarray(B, dtype=float) for B in bases])
    pin.computeJointJacobians(model, data, q)
    return frames.torque_map(model, data)


def hand_joint(model: pin.Model, frame_ids: Sequence[int]) -> int:
    """The deepest joint that supports every frame of ``frame_ids`` (the hand; 0, the
    universe, when no joint carries them all or there are none)."""
    chains = [list(model.supports[model.frames[fid].parentJoint]) for fid in frame_ids]
    common = 0
    for joints in zip(*chains):
        if len(set(joints)) > 1:
            break
        common = joints[0]
    return int(common)


@dataclasses.dataclass(frozen=True, eq=False)
class ContactFrames:
    """Contact frames fixed on model frames, read once for the torque map at any q.

    Attributes:
        frame_ids: the model frame f_i each contact c_i is fixed to (k,).
        fMcs: the contact frames in those frames (k poses).
        wrench_maps: ``cXf_i^T B_i`` (6, d_i) each: a contact force f_i as the wrench
            on frame f_i, so that ``T_i = J_fi^T cXf_i^T B_i`` (``J_ci = cXf_i J_fi``).
        hand_joint: the deepest joint carrying every f_i (:func:`hand_joint`).
    """

    frame_ids: tuple[int, ...]
    fMcs: tuple[pin.SE3, ...]
    wrench_maps: tuple[np.ndarray, ...]
    hand_joint: int

    @classmethod
    def on(
        cls,
        model: pin.Model,
        frame_ids: Sequence[int],
        fMcs: Sequence[pin.SE3],
        bases: Sequence[np.ndarray],
    ) -> ContactFrames:
        """The frames of validated ids, placements and bases (one per contact)."""
        maps = [fMc.inverse().toActionMatrix().T @ B for fMc, B in zip(fMcs, bases)]
        for array in maps:
            freeze(array)
        ids = tuple(int(fid) for fid in frame_ids)
        return cls(ids, tuple(fMcs), tuple(maps), hand_joint(model, ids))

    def torque_map(self, model: pin.Model, data: pin.Data) -> np.ndarray:
        """``T = [J_c1^T B_1 ... J_ck^T B_k]`` (nv, sum d_i) at the configuration of the
        last ``pin.computeJointJacobians(model, data, q)``."""
        blocks = [
            pin.getFrameJacobian(model, data, fid, pin.LOCAL).T @ M
            for fid, M in zip(self.frame_ids, self.wrench_maps)
        ]
        return np.hstack(blocks) if blocks else np.zeros((model.nv, 0))

    def world_poses(self, data: pin.Data) -> tuple[pin.SE3, ...]:
        """``wMc_i = wMf_i fMc_i`` after ``pin.updateFramePlacements(model, data)``."""
        return tuple(data.oMf[fid] * fMc for fid, fMc in zip(self.frame_ids, self.fMcs))


_VELOCITY_NAMES: weakref.WeakKeyDictionary[pin.Model, tuple[str, ...]] = weakref.WeakKeyDictionary()


def velocity_names(model: pin.Model) -> tuple[str, ...]:
    """Name of each velocity coordinate, the entries of ``tau`` (joint name, suffixed by
    the axis for multi-dof joints); computed once per model."""
    names = _VELOCITY_NAMES.get(model)
    if names is None:
        listed: list[str] = []
        for nv, name in zip(list(model.nvs)[1:], list(model.names)[1:]):
            listed += [name] if nv == 1 else [f"{name}[{i}]" for i in range(nv)]
        names = _VELOCITY_NAMES[model] = tuple(listed)
    return names
