"""Hyperstatic grasps: the passive internal forces N(G) ∩ N(T), against grasps whose
passive subspace is known by hand, the built-in robots, and invariance to units and frames."""

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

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


HYPERSTATIC = {"panda": 1, "so101": 1, "z1": 1, "g1_dex3": 3}


@pytest.mark.parametrize("name", ["allegro", "ur5_allegro", *HYPERSTATIC])
def test_the_budget_keeps_its_forces_off_the_passive_subspace(assemblies, name):
    asm = assemblies[name]
    excluded = statics.torque_budget(asm, asm.q_grasp)
    allowed = statics.torque_budget(asm, asm.q_grasp, passive_internal_forces="allow")
    passive = excluded.passive_internal
    assert passive.dim == HYPERSTATIC.get(name, 0) == allowed.passive_internal.dim
    assert excluded.hyperstatic is (passive.dim > 0)
    f = excluded.forces.forces
    np.testing.assert_allclose(passive.constraint @ f, 0.0, atol=1e-9)
    assert excluded.forces.residual < 1e-7 and max(excluded.preload) < 1e-8
    # A constraint more: never more capacity than with the passive forces allowed.
    assert excluded.capacity.value <= allowed.capacity.value + 1e-9
    if not passive.dim:  # not hyperstatic: the very same numbers
        np.testing.assert_array_equal(allowed.forces.forces, f)
        assert allowed.capacity == excluded.capacity


def test_the_changed_numbers_of_the_hyperstatic_built_ins(assemblies):
    """Where a built-in is hyperstatic, its soft pads' (or fingertips') torsion pairs are
    passive: the min-norm forces of so101 and z1 leaned on a torsion pair of about 1e-3 N m
    and no longer do; g1_dex3's capacity no longer counts its torsion pairs; the verdicts
    stay OK."""
    changes = {}
    for name in HYPERSTATIC:
        asm = assemblies[name]
        excluded = statics.torque_budget(asm, asm.q_grasp)
        allowed = statics.torque_budget(asm, asm.q_grasp, passive_internal_forces="allow")
        assert excluded.status is allowed.status is statics.BudgetStatus.OK
        changes[name] = (
            float(np.max(np.abs(excluded.forces.forces - allowed.forces.forces))),
            excluded.capacity.value,
            allowed.capacity.value,
            allowed.preload[1],
        )
    assert changes["panda"][0] < 1e-9 and changes["panda"][1] == pytest.approx(changes["panda"][2])
    for name in ("so101", "z1"):
        assert 1e-4 < changes[name][0] < 1e-2 and 1e-4 < changes[name][3] < 1e-2
        assert changes[name][1] == pytest.approx(changes[name][2], rel=1e-6)
    assert changes["g1_dex3"][1] == pytest.approx(2.00618, abs=1e-4)
    assert changes["g1_dex3"][2] == pytest.approx(2.01220, abs=1e-4)


def test_the_report_and_the_document_say_when_a_grasp_is_hyperstatic(assemblies):
    from statics.cli.report import format_budget

    asm = assemblies["panda"]
    b = statics.torque_budget(asm, asm.q_grasp)
    text = format_budget(b)
    assert (
        "1 of the internal forces, e.g. the torsion pair between left and right, is produced "
        "by no joint (a hyperstatic grasp): the budget does not count them." in text
    )
    document = b.to_dict()["passive_internal"]
    assert document["dimension"] == 1 and document["excluded"] is True
    np.testing.assert_allclose(np.array(document["basis"]).T, b.passive_internal.basis)
    allowed = statics.torque_budget(asm, asm.q_grasp, passive_internal_forces="allow")
    assert "Passive internal forces allowed: the forces rely on a preload" in format_budget(allowed)
    assert "hyperstatic" not in format_budget(
        statics.torque_budget(assemblies["allegro"], assemblies["allegro"].q_grasp)
    )


def test_the_sweep_reports_the_passive_dimension_and_equals_the_budget(assemblies, rng):
    asm = assemblies["panda"]
    Q = np.tile(asm.q_grasp, (6, 1))
    Q[:, :7] += 0.2 * rng.normal(size=(6, 7))
    Q = np.clip(Q, asm.model.lowerPositionLimit, asm.model.upperPositionLimit)
    result = statics.sweep(asm, Q, chunk_size=4)
    np.testing.assert_array_equal(result.hyperstatic, 1)
    for i, q in enumerate(Q):
        b = statics.torque_budget(asm, q, result.held(i), result.options)
        np.testing.assert_allclose(result.utilisation[i], b.utilisation, atol=1e-9)
        assert result.capacity[i] == pytest.approx(b.capacity.value, abs=1e-9)
        assert statics.manipulator.sweep.BUDGET_STATUSES[result.status[i]] is b.status


def test_the_picture_joins_the_passive_pair_with_a_dashed_line(assemblies):
    from statics.pictures.scenes import budget_scene

    asm = assemblies["panda"]
    b = statics.torque_budget(asm, asm.q_grasp)
    tree = budget_scene(asm, b).window.tree["meshcat"]
    assert len(tree["lines"]["passive"]["left-right"]) == 9  # dashes between the two pads
    allegro = assemblies["allegro"]
    scene = budget_scene(allegro, statics.torque_budget(allegro, allegro.q_grasp))
    assert "passive" not in scene.window.tree["meshcat"]["lines"]


def scaled_robot(scale: float, parallel: bool) -> pin.Model:
    """Two soft pads facing each other, 0.1 scale m apart: on one link (a fork) or on two
    prismatic fingers (a parallel gripper), every length times ``scale``."""
    model = pin.Model()
    joints = []
    for name in ("left", "right") if parallel else ("fork",):
        j = model.addJoint(
            0, pin.JointModelPY() if parallel else pin.JointModelRZ(), pin.SE3.Identity(), name
        )
        model.appendBodyToJoint(j, pin.Inertia.FromSphere(1.0, 0.05 * scale), pin.SE3.Identity())
        joints.append(j)
    for k, (name, side) in enumerate((("left", -1.0), ("right", 1.0))):
        R = pin.utils.rotate("x", side * np.pi / 2)
        placement = pin.SE3(R, scale * np.array([0.01, 0.05 * side, 0.3]))
        model.addFrame(
            pin.Frame(name, joints[k % len(joints)], 0, placement, pin.FrameType.OP_FRAME)
        )
    return model


@settings(max_examples=20)
@given(
    scale=st.sampled_from([1e-3, 1.0, 1e3]),
    parallel=st.booleans(),
    offset=st.lists(st.floats(-0.2, 0.2), min_size=3, max_size=3),
    angle=st.floats(-np.pi, np.pi),
)
def test_the_passive_subspace_does_not_depend_on_units_or_the_object_frame(
    scale, parallel, offset, angle
):
    """The same grasp in mm or km, with the object frame moved and turned: the same
    number of passive forces, and the same subspace (its projector, torsions in N m per m)."""
    model = scaled_robot(scale, parallel)
    data = model.createData()
    q = pin.neutral(model)
    pin.framesForwardKinematics(model, data, q)
    ids = [model.getFrameId(n) for n in ("left", "right")]
    soft = statics.ContactModel.SOFT_FINGER
    T = statics.torque_map(model, data, q, ids, [pin.SE3.Identity()] * 2, [soft.basis] * 2)
    projectors = []
    for wMo in (
        pin.SE3(np.eye(3), scale * np.array([0.01, 0.0, 0.3])),
        pin.SE3(pin.utils.rotate("z", angle), scale * (np.array([0.01, 0.0, 0.3]) + offset)),
    ):
        grasp = statics.Grasp(
            [statics.Contact(wMo.actInv(data.oMf[f]), soft, 0.5, 0.005 * scale) for f in ids]
        )
        passive = passive_internal(grasp, T, rotational_coordinates(model))
        assert passive.dim == (1 if parallel else 2)
        D = np.tile([1.0, 1.0, 1.0, scale], 2)  # torsion per unit of length
        basis = passive.basis / D[:, None]
        projectors.append(basis @ np.linalg.pinv(basis))
    np.testing.assert_allclose(projectors[0], projectors[1], atol=1e-9)
