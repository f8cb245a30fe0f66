"""Closing the hand on an object (robots.closing), checked with independent coal queries."""

import coal
import numpy as np
import pinocchio as pin
import pytest

from robots.closing import ClosingStatus, FingerStatus, close_hand, travel_limit
from statics.cli.main import main
from statics.exceptions import InvalidValueError, ShapeError, UnknownNameError
from statics.geometry import DEFAULT_TOLERANCE, DetectionStatus, RigidObject
from statics.manipulator.budget import BudgetStatus, torque_budget

TOL = DEFAULT_TOLERANCE


def placed_object(asm):
    """The object of the default placement: a sphere (Allegro) or a cube (Panda)."""
    placement = asm.place_object(asm.q_grasp)
    if asm.name == "panda":
        return RigidObject.box(placement.shape.size).moved_to(placement.wMo)
    return RigidObject.sphere(placement.shape.radius).moved_to(placement.wMo)


def finger_distance(asm, tip, q, obj):
    """Smallest coal distance between the object and the geometry that the finger's joints move."""
    model = asm.model
    moved = [j for j in range(1, model.njoints) if _moves(model, tip, j)]
    data, geometry_data = model.createData(), pin.GeometryData(asm.collision_model)
    pin.updateGeometryPlacements(model, data, asm.collision_model, geometry_data, q)
    shape_tf = coal.Transform3s(obj.wMs.rotation, obj.wMs.translation)
    distances = []
    for g, wMg in zip(asm.collision_model.geometryObjects, geometry_data.oMg):
        if g.parentJoint in moved:
            result = coal.DistanceResult()
            tf = coal.Transform3s(wMg.rotation, wMg.translation)
            coal.distance(g.geometry, tf, obj.geometry, shape_tf, coal.DistanceRequest(), result)
            distances.append(result.min_distance)
    return min(distances)


def _moves(model, tip, joint):
    closing_joints = {model.getJointId(name) for name in tip.joints}
    return any(
        j in closing_joints and tip.closing_direction[model.joints[j].idx_v] != 0.0
        for j in model.supports[joint]
    )


@pytest.fixture(scope="module")
def allegro_closing(assemblies):
    asm = assemblies["allegro"]
    obj = placed_object(asm)
    return asm, obj, close_hand(asm, obj)


def test_allegro_closes_on_the_sphere_with_every_finger_touching(allegro_closing):
    asm, obj, closing = allegro_closing
    assert closing.status is ClosingStatus.CLOSED
    assert closing.reached == tuple(tip.name for tip in asm.fingertips)
    assert closing.detection.status is DetectionStatus.CONTACT
    centre, radius = obj.wMo.translation, obj.size[0]
    for finger, tip in zip(closing.fingers, asm.fingertips):
        assert finger.status is FingerStatus.REACHED
        assert abs(finger.distance) <= TOL
        assert abs(finger_distance(asm, tip, closing.q, obj)) <= TOL
        touching = [c for c in closing.detection.contacts if c.name == tip.name]
        assert touching, f"no contact on {tip.name}"
        for c in touching:  # on the sphere, normal towards its centre, within the tolerance
            assert np.linalg.norm(c.p_world - centre) == pytest.approx(radius, abs=1e-6)
            np.testing.assert_allclose(c.n_world, (centre - c.p_world) / radius, atol=1e-6)
            assert -TOL <= c.distance <= TOL


def test_allegro_fingers_touch_nothing_before_they_stop(allegro_closing):
    """Sampled along each closing path up to the stop: the finger stays clear (no tunnelling)."""
    asm, obj, closing = allegro_closing
    for finger, tip in zip(closing.fingers, asm.fingertips):
        for s in np.linspace(0.0, 0.97 * finger.travel, 12):
            q = pin.integrate(asm.model, closing.q_open, s * tip.closing_direction)
            assert finger_distance(asm, tip, q, obj) > TOL


def test_closed_configuration_moves_only_the_closing_joints_within_limits(allegro_closing):
    asm, _, closing = allegro_closing
    model = asm.model
    moved = np.flatnonzero(closing.q != closing.q_open)
    closing_joints = np.flatnonzero(sum(np.abs(t.closing_direction) for t in asm.fingertips))
    assert set(moved) <= set(closing_joints)  # Allegro: nq == nv, same indices
    assert np.all(closing.q >= model.lowerPositionLimit)
    assert np.all(closing.q <= model.upperPositionLimit)
    expected = closing.q_open + sum(
        f.travel * t.closing_direction for f, t in zip(closing.fingers, asm.fingertips)
    )
    np.testing.assert_allclose(closing.q, expected, atol=1e-12)


def test_budget_on_the_closed_grasp(allegro_closing):
    asm, obj, closing = allegro_closing
    b = torque_budget(asm, closing.q, held=closing.held, object_mass=0.3)
    assert b.status is BudgetStatus.OK
    assert [c.name for c in b.contacts] == [c.name for c in closing.detection.contacts]
    assert b.held.wMo.isApprox(obj.wMo)


def test_ur5_allegro_closes_like_the_hand_alone(assemblies, allegro_closing):
    """The same hand and object, relatively: the same finger travels."""
    _, _, alone = allegro_closing
    asm = assemblies["ur5_allegro"]
    closing = close_hand(asm, placed_object(asm))
    assert closing.status is ClosingStatus.CLOSED
    for finger, reference in zip(closing.fingers, alone.fingers):
        assert finger.travel == pytest.approx(reference.travel, abs=1e-9)
        assert finger.geometry == reference.geometry
    assert closing.detection.status is DetectionStatus.CONTACT
    assert len(closing.detection.contacts) == len(alone.detection.contacts)


def test_panda_closes_on_the_cube_at_the_analytic_opening(assemblies):
    """Pad faces are 2 q - 0.04 mm apart and the cube edge is 50 - 0.04 mm: contact at q = 25 mm."""
    asm = assemblies["panda"]
    obj = placed_object(asm)
    closing = close_hand(asm, obj)
    assert closing.status is ClosingStatus.CLOSED
    for tip in asm.fingertips:
        q_finger = closing.q[asm.model.joints[asm.model.getJointId(tip.joints[0])].idx_q]
        assert q_finger == pytest.approx(0.025, abs=TOL)
    data = asm.model.createData()
    pin.framesForwardKinematics(asm.model, data, closing.q)
    for c, tip in zip(closing.detection.contacts, asm.fingertips):  # at the pad centres
        pad = data.oMf[tip.frame_id]
        np.testing.assert_allclose(c.p_world, pad.translation, atol=TOL)
        np.testing.assert_allclose(c.n_world, pad.rotation[:, 2], atol=1e-9)


def test_object_out_of_reach_gives_no_contacts_and_a_status(assemblies):
    asm = assemblies["allegro"]
    obj = placed_object(asm)
    far = obj.moved_to(pin.SE3(np.eye(3), obj.wMo.translation + np.array([0.0, 0.0, 0.5])))
    closing = close_hand(asm, far)
    assert closing.status is ClosingStatus.MISSED and closing.reached == ()
    assert closing.detection.status is DetectionStatus.NO_CONTACT
    assert closing.detection.contacts == () and closing.held.contacts == ()
    for finger, tip in zip(closing.fingers, asm.fingertips):
        assert finger.status is FingerStatus.AT_LIMIT
        assert finger.travel == finger.travel_limit and finger.distance > 0.1
        q = closing.q[np.flatnonzero(tip.closing_direction)]
        lower = asm.model.lowerPositionLimit[np.flatnonzero(tip.closing_direction)]
        upper = asm.model.upperPositionLimit[np.flatnonzero(tip.closing_direction)]
        at_limit = np.minimum(np.abs(q - lower), np.abs(q - upper))
        assert np.min(at_limit) == pytest.approx(0.0, abs=1e-12)  # one joint at its limit


def test_finger_inside_the_object_at_the_start_is_blocked(assemblies):
    asm = assemblies["allegro"]
    data = asm.model.createData()
    pin.framesForwardKinematics(asm.model, data, asm.q_open)
    tip = asm.fingertip("index")
    obj = RigidObject.sphere(0.01, data.oMf[tip.frame_id])  # around the index tip
    closing = close_hand(asm, obj)
    index = closing.fingers[0]
    assert (index.name, index.status, index.travel) == ("index", FingerStatus.BLOCKED, 0.0)
    assert index.distance < -TOL
    assert [f.status for f in closing.fingers[1:]] == [FingerStatus.AT_LIMIT] * 3
    assert closing.status is ClosingStatus.MISSED
    assert closing.detection.status is DetectionStatus.PENETRATION


def test_some_fingers_reach_a_box_and_the_thumb_misses_it(assemblies):
    """A 50 mm cube where the sphere was: the thumb's path passes beside it (PARTIAL)."""
    asm = assemblies["allegro"]
    cube = RigidObject.box([0.05] * 3).moved_to(placed_object(asm).wMo)
    closing = close_hand(asm, cube)
    assert closing.status is ClosingStatus.PARTIAL
    assert closing.reached == ("index", "middle", "ring")
    assert closing.fingers[3].status is FingerStatus.AT_LIMIT
    assert [c.name for c in closing.detection.contacts] == ["index", "middle", "ring"]


def test_closing_a_subset_of_fingers_leaves_the_others_open(assemblies, allegro_closing):
    asm, obj, everything = allegro_closing
    closing = close_hand(asm, obj, fingertips=["thumb", "index"])
    assert [f.name for f in closing.fingers] == ["thumb", "index"]
    assert closing.status is ClosingStatus.CLOSED
    for name in ("middle", "ring"):
        joints = np.flatnonzero(asm.fingertip(name).closing_direction)
        np.testing.assert_array_equal(closing.q[joints], asm.q_open[joints])
    travels = {f.name: f.travel for f in everything.fingers}
    assert {f.name: f.travel for f in closing.fingers} == pytest.approx(
        {name: travels[name] for name in ("thumb", "index")}, abs=1e-12
    )


def test_travel_limit_stops_at_the_first_joint_limit(assemblies):
    asm = assemblies["allegro"]
    model = asm.model
    for tip in asm.fingertips:
        s_max = travel_limit(model, asm.q_open, tip.closing_direction)
        q = asm.q_open + s_max * tip.closing_direction
        assert np.all(q <= model.upperPositionLimit + 1e-12)
        assert np.min(np.abs(q - model.upperPositionLimit)) == pytest.approx(0.0, abs=1e-12)


def test_bad_closing_input_raises_typed_errors(assemblies):
    asm = assemblies["allegro"]
    obj = RigidObject.sphere(0.03)
    with pytest.raises(InvalidValueError):
        close_hand(asm, obj, tolerance=0.0)
    with pytest.raises(InvalidValueError):
        close_hand(asm, obj, stride=-1e-3)
    with pytest.raises(UnknownNameError):
        close_hand(asm, obj, fingertips=["pinky"])
    with pytest.raises(InvalidValueError):
        close_hand(asm, obj, fingertips=["index", "index"])
    with pytest.raises(ShapeError):
        close_hand(asm, obj, q_open=np.zeros(3))
    outside = np.array(asm.q_open)
    outside[1] = asm.model.upperPositionLimit[1] + 0.1
    with pytest.raises(InvalidValueError):
        close_hand(asm, obj, q_open=outside)


def test_cli_closes_the_hand_on_an_object_shape(capsys, tmp_path):
    assert main(["budget", "--robot", "allegro", "--object", "sphere:0.04"]) == 0
    text = capsys.readouterr().out
    assert "CLOSED (4 of 4 fingers reach it)" in text and "sphere r = 40.0 mm" in text
    assert "Status: OK" in text
    assert main(["budget", "--robot", "allegro", "--object", "sphere:0.3"]) == 1
    assert "intersects the hand" in capsys.readouterr().out
    for bad in ("cone:0.1", "box:0.1,0.2", "sphere:-0.04", f"mesh:{tmp_path / 'none.stl'}"):
        assert main(["budget", "--robot", "allegro", "--object", bad]) == 2
        assert "error:" in capsys.readouterr().err


@pytest.mark.parametrize("name", ["so101", "z1"])
def test_a_rigid_fixed_jaw_stays_and_the_moving_jaw_closes_once(assemblies, name):
    """The fixed jaw lists no joints: it stays (RIGID); the gripper joint moves by the moving
    jaw's travel alone (counted twice, it would push the jaw into the ball)."""
    asm = assemblies[name]
    placement = asm.place_object(asm.q_grasp)
    # a ball 1 mm narrower than the pads' gap (the pads sit within a millimetre of the
    # jaws' meshes: so101's fixed jaw touches it, z1's is 0.5 mm inside it)
    ball = RigidObject.sphere(placement.shape.size[2] / 2 - 5e-4).moved_to(placement.wMo)
    closing = close_hand(asm, ball)
    fixed, moving = closing.fingers
    assert fixed.status is FingerStatus.RIGID and fixed.travel == 0.0
    assert moving.status is FingerStatus.REACHED and closing.stayed == ("fixed_jaw",)
    direction = asm.fingertip("moving_jaw").closing_direction
    np.testing.assert_allclose(closing.q, asm.q_open + moving.travel * direction, atol=1e-15)
    # the rigid jaw's distance where it stayed: an independent coal query; it counts as
    # reaching the ball when within the tolerance
    distance = finger_distance_on_link(asm, asm.fingertip("fixed_jaw"), closing.q, ball)
    assert fixed.distance == pytest.approx(distance, abs=1e-12)
    touches = abs(distance) <= TOL
    assert touches == (name == "so101")
    assert closing.reached == (("fixed_jaw", "moving_jaw") if touches else ("moving_jaw",))
    assert closing.status is (ClosingStatus.CLOSED if touches else ClosingStatus.PARTIAL)


def finger_distance_on_link(asm, tip, q, obj):
    """Smallest coal distance between the object and the geometry of the tip's own link."""
    model = asm.model
    joint = model.frames[tip.frame_id].parentJoint
    data, geometry_data = model.createData(), pin.GeometryData(asm.collision_model)
    pin.updateGeometryPlacements(model, data, asm.collision_model, geometry_data, q)
    shape_tf = coal.Transform3s(obj.wMs.rotation, obj.wMs.translation)
    distances = []
    for g, wMg in zip(asm.collision_model.geometryObjects, geometry_data.oMg):
        if g.parentJoint == joint:
            result = coal.DistanceResult()
            tf = coal.Transform3s(wMg.rotation, wMg.translation)
            coal.distance(g.geometry, tf, obj.geometry, shape_tf, coal.DistanceRequest(), result)
            distances.append(result.min_distance)
    return min(distances)
