"""sweep: per-configuration torque budgets as arrays, equal to torque_budget one by one."""

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

import statics
from statics import UnknownNameError
from statics.manipulator.torques import hand_joint

ROBOT = "ur5_allegro"


def arm_configurations(assembly, rng, n, spread=0.3):
    """n configurations: the arm moved around its grasp pose, the hand at its grasp."""
    Q = np.tile(assembly.q_grasp, (n, 1))
    Q[:, :6] += spread * rng.normal(size=(n, 6))
    return Q


def assert_point_equals_budget(point, budget, capacity=True):
    """Every field of the sweep's point equals the same field of the budget."""
    fields = {f.name for f in dataclasses.fields(point)} | {"wMo"}
    checked = {"status", "utilisation", "most_loaded_joint", "margin", "capacity"}
    checked |= {"friction_utilisation", "wMo"}
    assert fields == checked  # a new field must be compared here
    assert point.status is budget.status
    np.testing.assert_allclose(point.utilisation, budget.utilisation, rtol=0, atol=1e-9)
    assert point.most_loaded_joint == budget.most_loaded_joint
    assert point.margin == pytest.approx(budget.margin, abs=1e-9)
    # Friction use against the true mu, as in the budget's contacts (at most 1 / S).
    use = [c.friction_utilisation for c in budget.contacts]
    np.testing.assert_allclose(point.friction_utilisation, use, rtol=0, atol=1e-9)
    assert point.friction_utilisation.max() <= 1.0 / budget.options.safety_factor + 1e-9
    np.testing.assert_allclose(point.wMo.homogeneous, budget.held.wMo.homogeneous, atol=0)
    if not capacity:
        assert point.capacity is None
        return
    assert point.capacity.status is budget.capacity.status
    assert point.capacity.value == pytest.approx(budget.capacity.value, abs=1e-9)
    assert point.capacity.binding_joints == budget.capacity.binding_joints
    assert point.capacity.binding_contacts == budget.capacity.binding_contacts


@pytest.mark.parametrize("objective", ["min_norm", "torque_aware"])
@pytest.mark.parametrize("capacity", [True, False])
def test_sweep_equals_torque_budget_at_every_configuration(assemblies, rng, objective, capacity):
    assembly = assemblies[ROBOT]
    Q = arm_configurations(assembly, rng, 12)
    options = statics.BudgetOptions(object_mass=0.6, objective=objective)
    result = statics.sweep(assembly, Q, options=options, capacity=capacity, chunk_size=5)
    assert len(result) == len(Q) and result.options == options
    for i, q in enumerate(Q):
        budget = statics.torque_budget(assembly, q, result.held(i), result.options)
        assert_point_equals_budget(result[i], budget, capacity)


def test_sweep_object_moves_with_the_hand(assemblies, rng):
    """wMo(q) = wMa(q) aMo: the object keeps its pose in the hand frame, by Pinocchio's FK."""
    assembly = assemblies[ROBOT]
    Q = arm_configurations(assembly, rng, 5)
    result = statics.sweep(assembly, Q, object_mass=0.3)
    model, data = assembly.model, assembly.model.createData()
    held0 = assembly.place_object(Q[0])
    anchor = model.getJointId(result.hand_joint)
    pin.forwardKinematics(model, data, Q[0])
    aMo = data.oMi[anchor].inverse() * held0.wMo
    assert result.hand_joint == "wrist_3_joint"
    for i, q in enumerate(Q):
        pin.forwardKinematics(model, data, q)
        expected = data.oMi[anchor] * aMo
        np.testing.assert_allclose(result.object_position[i], expected.translation, atol=1e-12)
        np.testing.assert_allclose(result.object_rotation[i], expected.rotation, atol=1e-12)
    # The arm moved: the object did too (a sweep that kept it fixed would fail here).
    assert np.ptp(result.object_position, axis=0).max() > 0.05


def test_sweep_with_the_object_placed_at_every_configuration(assemblies, rng):
    assembly = assemblies[ROBOT]
    Q = arm_configurations(assembly, rng, 4)
    Q[:, 6:] += 0.02 * rng.normal(size=(4, 16))  # fingers move: the placement changes
    result = statics.sweep(assembly, Q, replace_each=True, object_mass=0.3)
    for i, q in enumerate(Q):
        held = assembly.place_object(q)
        np.testing.assert_allclose(result.object_position[i], held.wMo.translation, atol=1e-12)
        budget = statics.torque_budget(assembly, q, held, object_mass=0.3)
        assert_point_equals_budget(result[i], budget)
        # held(i) is configuration i's own placement, contacts included.
        again = statics.torque_budget(assembly, q, result.held(i), result.options)
        assert_point_equals_budget(result[i], again)
        for mine, theirs in zip(result.held(i).contacts, held.contacts):
            np.testing.assert_allclose(mine.fMc.homogeneous, theirs.fMc.homogeneous, atol=0)
    fingertip_moves = [result.held(i).contacts[0].fMc.translation for i in range(len(Q))]
    assert np.ptp(fingertip_moves, axis=0).max() > 1e-4  # the contacts did move


def test_sweep_arrays_have_the_documented_shapes(assemblies, rng):
    assembly = assemblies[ROBOT]
    Q = arm_configurations(assembly, rng, 7)
    result = statics.sweep(assembly, Q, chunk_size=3)
    nv, k = assembly.model.nv, 4
    assert result.status.shape == result.margin.shape == result.capacity.shape == (7,)
    assert result.utilisation.shape == result.binding_joints.shape == (7, nv)
    assert result.friction_utilisation.shape == result.binding_contacts.shape == (7, k)
    assert result.object_position.shape == (7, 3)
    np.testing.assert_allclose(result.margin, 1 - result.utilisation.max(axis=1))
    with pytest.raises(ValueError):
        result.utilisation[0, 0] = 1.0
    i, j = result.worst
    assert result.utilisation[i, j] == result.utilisation.max()


def test_hand_joint_is_the_deepest_common_support(assemblies):
    assembly = assemblies[ROBOT]
    model = assembly.model
    ids = [tip.frame_id for tip in assembly.fingertips]
    assert model.names[hand_joint(model, ids)] == "wrist_3_joint"
    one_finger = hand_joint(model, ids[:1])
    assert model.names[one_finger] == model.names[model.frames[ids[0]].parentJoint]


def test_bad_sweep_input(assemblies):
    assembly = assemblies[ROBOT]
    q = np.asarray(assembly.q_grasp)
    with pytest.raises(UnknownNameError, match="object_mas"):
        statics.sweep(assembly, q[None], object_mas=1.0)
    with pytest.raises(statics.ShapeError):
        statics.sweep(assembly, q[None, :5])
    with pytest.raises(statics.InvalidValueError, match="at least one configuration"):
        statics.sweep(assembly, np.zeros((0, q.size)))
    bad = np.tile(q, (3, 1))
    bad[2, 0] = np.nan
    with pytest.raises(statics.NonFiniteError, match=r"Q\[0:3\]"):
        statics.sweep(assembly, bad)
    with pytest.raises(statics.InvalidValueError, match="recipe"):
        statics.sweep(assembly, q[None], client=object())
    with pytest.raises(statics.InvalidValueError, match="chunk_size"):
        statics.sweep(assembly, q[None], chunk_size=0)


def test_a_configuration_outside_the_joint_limits_is_refused_unless_allowed(assemblies):
    ur5_allegro = assemblies["ur5_allegro"]
    Q = np.tile(ur5_allegro.q_grasp, (3, 1))
    Q[2, 0] += 100.0  # shoulder_pan_joint far beyond its limit
    with pytest.raises(statics.InvalidValueError, match=r"Q\[2\]"):
        statics.sweep(ur5_allegro, Q, capacity=False)
    allowed = statics.sweep(ur5_allegro, Q, capacity=False, allow_outside_limits=True)
    assert len(allowed) == 3
