"""Hyperstatic grasps: the passive internal forces N(G) ∩ N(T), against grasps whose
passive subspace is known by hand, the built-in robots, and invariance to units and frames."""

import numpy as np
import pinocchio as pin
import pytest

import statics
from statics.manipulator.budget import steps
from statics.manipulator.passive import passive_internal, rotational_coordinates


def one_link_robot(prismatic: bool = False) -> pin.Model:
    """A base joint (revolute about z, or prismatic along x) and one link carrying two
    contact frames 0.1 m apart, facing each other along y."""
    model = pin.Model()
    joint = pin.JointModelPX() if prismatic else pin.JointModelRZ()
    j = model.addJoint(0, joint, pin.SE3.Identity(), "base")
    model.appendBodyToJoint(j, pin.Inertia.FromSphere(1.0, 0.05), pin.SE3.Identity())
    body = model.addFrame(pin.Frame("link", j, 0, pin.SE3.Identity(), pin.FrameType.BODY))
    for name, side in (("left", -1.0), ("right", 1.0)):
        R = pin.utils.rotate("x", side * np.pi / 2)  # z of the contact frame along -side y
        placement = pin.SE3(R, np.array([0.0, 0.05 * side, 0.3]))
        model.addFrame(pin.Frame(name, j, body, placement, pin.FrameType.OP_FRAME))
    return model


def fork_grasp(model: pin.Model, contact_model: str, length_unit: float = 1.0):
    """The grasp of the two facing contacts (object at their midpoint) and its T."""
    data = model.createData()
    q = pin.neutral(model)
    pin.framesForwardKinematics(model, data, q)
    ids = [model.getFrameId(n) for n in ("left", "right")]
    wMo = pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.3]))
    contact = statics.ContactModel.parse(contact_model)
    gamma = 0.005 if contact.has_torsion else 0.0
    contacts = [
        statics.Contact(wMo.actInv(data.oMf[fid]), contact, 0.5, gamma, n)
        for fid, n in zip(ids, ("left", "right"))
    ]
    T = statics.torque_map(model, data, q, ids, [pin.SE3.Identity()] * 2, [contact.basis] * 2)
    return statics.Grasp(contacts), T


@pytest.mark.parametrize("prismatic", [False, True])
def test_two_point_contacts_on_one_link_have_one_passive_squeeze(prismatic):
    model = one_link_robot(prismatic)
    grasp, T = fork_grasp(model, "point")
    passive = passive_internal(grasp, T, rotational_coordinates(model))
    assert passive.dim == 1
    # By hand: the squeeze, equal normal forces, no tangential component.
    n = passive.basis[:, 0] / passive.basis[2, 0]
    np.testing.assert_allclose(n, [0, 0, 1, 0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(grasp.grasp_map() @ passive.basis, 0.0, atol=1e-12)
    np.testing.assert_allclose(T @ passive.basis, 0.0, atol=1e-12)
    assert "the squeeze between left and right" in passive.sentence(["left", "right"])


def test_two_soft_contacts_on_one_link_add_the_torsion_pair():
    model = one_link_robot()
    grasp, T = fork_grasp(model, "soft")
    passive = passive_internal(grasp, T, rotational_coordinates(model))
    assert passive.dim == 2
    # By hand: the squeeze (f_z equal) and the torsion pair (m_z equal in both frames,
    # opposite in the world since the normals are opposite).
    squeeze, torsion = np.zeros(8), np.zeros(8)
    squeeze[[2, 6]], torsion[[3, 7]] = 1.0, 1.0
    for v in (squeeze, torsion):
        coefficients = np.linalg.lstsq(passive.basis, v, rcond=None)[0]
        np.testing.assert_allclose(passive.basis @ coefficients, v, atol=1e-12)
    np.testing.assert_allclose(passive.constraint @ passive.basis, np.eye(2), atol=1e-12)
    assert passive.sentence(["left", "right"]).startswith("2 internal forces, e.g. the squeeze")


def test_contacts_on_two_joints_are_not_passive():
    """The same pads on two prismatic fingers (a parallel gripper): the squeeze is the
    fingers' own, only the torsion pair stays passive."""
    model = pin.Model()
    for name, side in (("left", -1.0), ("right", 1.0)):
        j = model.addJoint(0, pin.JointModelPY(), pin.SE3.Identity(), f"{name}_finger")
        model.appendBodyToJoint(j, pin.Inertia.FromSphere(0.1, 0.01), pin.SE3.Identity())
        R = pin.utils.rotate("x", side * np.pi / 2)
        placement = pin.SE3(R, np.array([0.0, 0.05 * side, 0.3]))
        model.addFrame(pin.Frame(name, j, 0, placement, pin.FrameType.OP_FRAME))
    grasp, T = fork_grasp(model, "soft")
    passive = passive_internal(grasp, T, rotational_coordinates(model))
    assert passive.dim == 1
    np.testing.assert_allclose(np.abs(passive.basis[[3, 7], 0]), np.abs(passive.basis[3, 0]))
    np.testing.assert_allclose(passive.basis[[0, 1, 2, 4, 5, 6], 0], 0.0, atol=1e-12)
    assert "torsion pair between left and right" in passive.sentence(["left", "right"])


def test_rotational_coordinates_read_the_joint_types():
    model = one_link_robot(prismatic=True)
    assert rotational_coordinates(model).tolist() == [False]
    assert rotational_coordinates(one_link_robot()).tolist() == [True]


@pytest.mark.parametrize(
    ("name", "dim"),
    [("allegro", 0), ("ur5_allegro", 0), ("panda", 1), ("so101", 1), ("z1", 1), ("g1_dex3", 3)],
)
def test_the_built_in_robots_passive_dimensions(assemblies, name, dim):
    """Against an independent null space: G and J^T built from Pinocchio here, torques
    divided by the characteristic length, numpy's SVD at a relative 1e-9."""
    asm = assemblies[name]
    options = statics.BudgetOptions()
    inputs = steps.check_inputs(asm, asm.q_grasp, None, options)
    held = steps.place(asm, inputs)
    kin = steps.kinematics(asm.model, steps.contact_frames(asm.model, held, options), inputs.q)
    grasp = steps.design_grasp(options, held.wMo, [c.name for c in held.contacts], kin.wMcs)
    passive = passive_internal(grasp, kin.T, rotational_coordinates(asm.model))
    assert passive.dim == dim
    data = asm.model.createData()
    pin.computeJointJacobians(asm.model, data, asm.q_grasp)
    pin.updateFramePlacements(asm.model, data)
    B = statics.ContactModel.SOFT_FINGER.basis
    blocks_T, blocks_G = [], []
    for c in held.contacts:
        J = c.fMc.inverse().toActionMatrix() @ pin.getFrameJacobian(
            asm.model, data, c.frame_id, pin.LOCAL
        )
        blocks_T.append(J.T @ B)
        oMc = held.wMo.actInv(data.oMf[c.frame_id] * c.fMc)
        blocks_G.append(oMc.toDualActionMatrix() @ B)
    L = statics.characteristic_length(grasp)
    M = np.vstack([np.hstack(blocks_G), np.hstack(blocks_T)])
    M[3:] /= L
    M[:, 3::4] *= L
    s = np.linalg.svd(M, compute_uv=False)
    assert M.shape[1] - int(np.sum(s > 1e-9 * s[0])) == dim
