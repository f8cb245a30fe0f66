"""Where spec parts go and what their fingertips are: a base placed in the world (checked
against Pinocchio's rnea on the rotated model), several prefixed copies of one model, the
TriFinger-style example holding a ball (budget, closing, MuJoCo), two pads on one frame and
a rigid fork (described, budgeted, closed).

Every robot is built once per module.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest
from specfiles import EXAMPLES, spec_of

import robots
import statics
from robots.closing import FingerStatus
from statics.cli.main import main
from statics.exceptions import SpecError
from statics.geometry import RigidObject
from statics.manipulator.budget import BudgetStatus, torque_budget
from statics.types import HeldObject

CEILING = EXAMPLES / "ur5_allegro_ceiling.toml"
TRIFINGER = EXAMPLES / "trifinger.toml"
FORK = EXAMPLES / "ur3_fork.toml"


@pytest.fixture(scope="module")
def ceiling() -> robots.Assembly:
    return robots.load(CEILING)


@pytest.fixture(scope="module")
def floor() -> robots.Assembly:
    """The ceiling example with its base back at the world origin."""
    spec = spec_of("examples/ur5_allegro_ceiling")
    del spec["parts"][0]["xyz"], spec["parts"][0]["rpy"]
    return robots.from_spec(spec)


@pytest.fixture(scope="module")
def trifinger() -> robots.Assembly:
    return robots.load(TRIFINGER)


@pytest.fixture(scope="module")
def fork() -> robots.Assembly:
    return robots.load(FORK)


@pytest.fixture(scope="module")
def allegro() -> robots.Assembly:
    return robots.load("allegro")


def base_pose() -> pin.SE3:
    """The ceiling example's base pose, from its spec: 1 m up, rotated by pi about x."""
    return pin.SE3(pin.rpy.rpyToMatrix(np.pi, 0.0, 0.0), np.array([0.0, 0.0, 1.0]))


def budget_torques_by_rnea(robot: robots.Assembly, budget) -> np.ndarray:
    """rnea(q, 0, 0, fext) with minus each contact's wrench (what the finger applies on the
    object) on its finger link: ``fext[j] = oMi[j]^-1 wMc (-B f)`` (DESIGN.md's recipe)."""
    model = robot.model
    data = model.createData()
    pin.forwardKinematics(model, data, budget.q)
    pin.updateFramePlacements(model, data)
    fext = pin.StdVec_Force()
    for _ in range(model.njoints):
        fext.append(pin.Force.Zero())
    basis = budget.options.model.basis
    for c in budget.contacts:
        joint = model.frames[model.getFrameId(c.frame)].parentJoint
        on_finger = c.wMc.act(pin.Force(-(basis @ c.force)))
        fext[joint] += data.oMi[joint].actInv(on_finger)
    zero = np.zeros(model.nv)
    return pin.rnea(model, data, budget.q, zero, zero, fext)


def test_the_base_pose_moves_every_world_pose(ceiling, floor, rng):
    wMb = base_pose()
    data_c, data_f = ceiling.model.createData(), floor.model.createData()
    geometry_c, geometry_f = (
        pin.GeometryData(ceiling.collision_model),
        pin.GeometryData(floor.collision_model),
    )
    assert [f.name for f in ceiling.model.frames] == [f.name for f in floor.model.frames]
    for _ in range(5):
        q = pin.randomConfiguration(floor.model)
        pin.framesForwardKinematics(ceiling.model, data_c, q)
        pin.framesForwardKinematics(floor.model, data_f, q)
        for i in range(1, floor.model.nframes):
            assert data_c.oMf[i].isApprox(wMb * data_f.oMf[i], 1e-12), floor.model.frames[i].name
        pin.updateGeometryPlacements(ceiling.model, data_c, ceiling.collision_model, geometry_c)
        pin.updateGeometryPlacements(floor.model, data_f, floor.collision_model, geometry_f)
        for a, b in zip(geometry_c.oMg, geometry_f.oMg):
            assert a.isApprox(wMb * b, 1e-12)


def with_gravity(robot: robots.Assembly, gravity: np.ndarray) -> robots.Assembly:
    model = pin.Model(robot.model)
    model.gravity = pin.Motion(gravity, np.zeros(3))
    return dataclasses.replace(robot, model=model)


def test_a_rotated_base_equals_gravity_rotated_the_other_way(ceiling, floor):
    """tau of the ceiling robot = tau of the floor robot under R^T g, object included."""
    R = base_pose().rotation
    g = floor.model.gravity.linear
    turned = with_gravity(floor, R.T @ g)
    for q in (ceiling.q_grasp, pin.randomConfiguration(floor.model)):
        zero = np.zeros(floor.model.nv)
        np.testing.assert_allclose(
            pin.rnea(ceiling.model, ceiling.model.createData(), q, zero, zero),
            pin.rnea(turned.model, turned.model.createData(), q, zero, zero),
            atol=1e-10,
        )
    b = torque_budget(ceiling, ceiling.q_grasp)
    assert b.status is BudgetStatus.OK
    np.testing.assert_allclose(b.tau, budget_torques_by_rnea(ceiling, b), atol=1e-9)
    weight = sum(c.wMc.rotation @ (b.options.model.basis @ c.force)[:3] for c in b.contacts)
    np.testing.assert_allclose(weight, -0.3 * g, atol=1e-8)  # the contacts lift the weight
    held = HeldObject(wMo=base_pose().inverse() * b.held.wMo, contacts=b.held.contacts)
    b_turned = torque_budget(turned, ceiling.q_grasp, held)
    np.testing.assert_allclose(b_turned.tau, b.tau, atol=1e-7)
    np.testing.assert_allclose(b_turned.tau_gravity, b.tau_gravity, atol=1e-10)


def two_hands(prefixes=("a_", "b_"), parent="world") -> dict:
    """Two Allegro hands: ``a`` at the origin, ``b`` 0.3 m along x, turned 90 deg about z."""
    spec = spec_of("allegro")
    hand = spec["parts"][0]
    spec["parts"] = [
        hand | {"prefix": prefixes[0]},
        hand
        | {"prefix": prefixes[1], "parent_frame": parent}
        | {"xyz": [0.3, 0.0, 0.0], "rpy": [0.0, 0.0, np.pi / 2]},
    ]
    tips = []
    for p in prefixes:
        for tip in spec["fingertips"]:
            tips.append(
                tip
                | {"name": p + tip["name"], "frame": p + tip["frame"]}
                | {"joints": [p + j for j in tip["joints"]]}
                | {"closing": {p + j: s for j, s in tip["closing"].items()}}
            )
    spec["fingertips"] = tips
    spec["limits"] = [group | {"joints": ["*joint_*"]} for group in spec["limits"]]
    for key in ("q_grasp", "q_open"):
        values = spec["configurations"][key]
        spec["configurations"][key] = {p + j: v for p in prefixes for j, v in values.items()}
    return spec


@pytest.fixture(scope="module")
def pair() -> robots.Assembly:
    return robots.from_spec(two_hands())


def test_two_prefixed_copies_are_the_model_twice(pair, allegro, rng):
    model, single = pair.model, allegro.model
    assert model.nq == 2 * single.nq and model.njoints == 2 * single.njoints - 1
    names = list(single.names)[1:]
    assert list(model.names)[1:] == [p + n for p in ("a_", "b_") for n in names]
    assert {g.name for g in pair.collision_model.geometryObjects} == {
        p + g.name for p in ("a_", "b_") for g in allegro.collision_model.geometryObjects
    }
    assert [t.frame for t in pair.fingertips[4:]] == ["b_" + t.frame for t in allegro.fingertips]
    np.testing.assert_array_equal(pair.effort_limits, 0.7)
    bMa = pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, np.pi / 2), np.array([0.3, 0.0, 0.0]))
    data, data_1 = model.createData(), single.createData()
    for _ in range(5):
        qa, qb = pin.randomConfiguration(single), pin.randomConfiguration(single)
        q = np.concatenate([qa, qb])
        pin.framesForwardKinematics(model, data, q)
        pin.framesForwardKinematics(single, data_1, qb)
        for i in range(1, single.nframes):
            name = "b_" + single.frames[i].name
            assert data.oMf[model.getFrameId(name)].isApprox(bMa * data_1.oMf[i], 1e-12)
        zero = np.zeros(single.nv)
        g_a = pin.rnea(single, single.createData(), qa, zero, zero)
        g_b = pin.rnea(single, single.createData(), qb, zero, zero)  # turned about g: equal
        g = pin.rnea(model, data, q, np.zeros(model.nv), np.zeros(model.nv))
        np.testing.assert_allclose(g, np.concatenate([g_a, g_b]), atol=1e-12)
    for tip, tip_1 in zip(pair.fingertips[:4], allegro.fingertips):
        assert tip.radius == tip_1.radius == pytest.approx(0.012)


def test_a_copy_mounted_on_a_frame_of_the_part_above(allegro):
    pair = robots.from_spec(two_hands(parent="a_link_3.0_tip"))
    model = pair.model
    data = model.createData()
    q = np.concatenate([allegro.q_grasp, allegro.q_grasp])
    pin.framesForwardKinematics(model, data, q)
    tip_a = data.oMf[model.getFrameId("a_link_3.0_tip")]
    bMa = pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, np.pi / 2), np.array([0.3, 0.0, 0.0]))
    data_1 = allegro.model.createData()
    pin.framesForwardKinematics(allegro.model, data_1, allegro.q_grasp)
    palm = allegro.model.getFrameId("palm_link")
    assert data.oMf[model.getFrameId("b_palm_link")].isApprox(tip_a * bMa * data_1.oMf[palm], 1e-12)
    assert model.frames[model.getFrameId("b_palm_link")].parentJoint == model.getJointId(
        "a_joint_3.0"
    )


def test_a_model_mounted_twice_without_prefixes_names_both_parts():
    spec = two_hands(prefixes=("", ""))
    spec["fingertips"] = spec["fingertips"][:4]
    with pytest.raises(SpecError) as caught:
        robots.from_spec(spec)
    message = str(caught.value)
    assert caught.value.key == "parts[1].prefix"
    assert "parts[1] ('allegro_right_hand')" in message and "parts[0]" in message
    assert "joint 'joint_0.0'" in message and "prefix" in caught.value.allowed
    spec = two_hands()
    spec["parts"][1]["name"] = "second hand"
    spec["parts"][1]["prefix"] = "a_"
    with pytest.raises(SpecError, match="parts\\[1\\] \\('second hand'\\)"):
        robots.from_spec(spec)


def test_the_trifinger_holds_a_ball_with_the_motors_limits(trifinger):
    model = trifinger.model
    assert model.nq == 9 and all(
        n.startswith(("f0_", "f120_", "f240_")) for n in list(model.names)[1:]
    )
    np.testing.assert_array_equal(trifinger.effort_limits, 0.396)
    b = torque_budget(trifinger, trifinger.q_grasp)
    assert b.status is BudgetStatus.OK, (b.status, b.most_loaded_joint)
    # the ball: 39.5 mm from each tip centre (ball 30 mm + tip 9.5 mm), at (0, 0, 0.12)
    np.testing.assert_allclose(b.held.wMo.translation, [0.0, 0.0, 0.12], atol=1e-5)
    assert b.held.description == "sphere r = 30.0 mm"
    np.testing.assert_allclose(b.tau, budget_torques_by_rnea(trifinger, b), atol=1e-9)
    # horizontal normals: friction alone lifts 0.3 kg; in the cones of mu / S (S = 2,
    # mu = 0.5, inner 8-edge cones) each tip presses with 2 m g / (3 mu) = 3.924 N,
    # at most 1 / cos(pi / 8) more where the lift falls between two cone edges
    normals = np.array([c.normal_force for c in b.contacts])
    assert np.all(normals >= 3.924 - 1e-3) and np.all(normals <= 3.924 / np.cos(np.pi / 8))
    # three copies 120 deg apart about gravity: equal torques on each finger
    # (to the spec's rounding: mounts to 1 um and 1 nrad)
    np.testing.assert_allclose(b.tau.reshape(3, 3), np.tile(b.tau[:3], (3, 1)), atol=1e-4)


def test_the_trifinger_closes_on_a_ball_and_holds_it(trifinger, capsys):
    centre = trifinger.place_object(trifinger.q_grasp).wMo
    closing = robots.close_hand(trifinger, RigidObject.sphere(0.03).moved_to(centre))
    assert closing.status is robots.ClosingStatus.CLOSED and not closing.stayed
    assert main(["budget", "--robot", str(TRIFINGER), "--object", "sphere:0.03"]) == 0
    out = capsys.readouterr().out
    assert "CLOSED (3 of 3 fingers reach it)" in out and "Status: OK" in out


@pytest.mark.sim
def test_the_trifinger_holds_the_ball_in_mujoco(capsys):
    pytest.importorskip("mujoco")
    argv = ["budget", "--robot", str(TRIFINGER), "--object", "sphere:0.03", "--simulate"]
    assert main(argv) == 0
    assert "HELD" in capsys.readouterr().out


def test_two_pads_on_one_frame_get_a_frame_each(fork):
    model = fork.model
    tool0 = model.getFrameId("tool0")
    left, right = fork.fingertips
    assert (left.frame, right.frame) == ("left_pad", "right_pad")
    assert left.frame_id != right.frame_id
    for tip, x, normal in ((left, 0.0275, [-1.0, 0.0, 0.0]), (right, -0.0275, [1.0, 0.0, 0.0])):
        frame = model.frames[tip.frame_id]
        assert frame.parentFrame == tool0
        # by hand: z the inward normal, x = tool0's y, y = z x x; at (x, 0, 45 mm) in tool0
        z, x_axis = np.array(normal), np.array([0.0, 1.0, 0.0])
        fMc = pin.SE3(np.column_stack([x_axis, np.cross(z, x_axis), z]), np.array([x, 0, 0.045]))
        assert frame.placement.isApprox(model.frames[tool0].placement * fMc, 1e-12)
        assert tip.pad_size == (0.02, 0.03) and not tip.can_close and tip.joints == ()


def test_a_rigid_fork_is_described_budgeted_and_stays_when_closing(fork, capsys):
    """Two rigid pads facing each other across the box: only a squeeze could hold it by
    friction, and no joint makes one (a hyperstatic grasp). The default budget says SLIPS;
    allowing the passive forces gives the old answer, the squeeze it needs said."""
    assert main(["robot", "describe", str(FORK)]) == 0
    out = capsys.readouterr().out
    assert "left_pad" in out and "right_pad" in out and out.count("no (rigid)") == 2
    b = torque_budget(fork, fork.q_grasp)
    assert b.passive_internal.dim == 2  # the squeeze and the torsion pair
    assert b.status is BudgetStatus.SLIPS and b.capacity.value == 0.0
    allowed = torque_budget(fork, fork.q_grasp, passive_internal_forces="allow")
    assert allowed.status is BudgetStatus.OK
    np.testing.assert_allclose(allowed.tau, budget_torques_by_rnea(fork, allowed), atol=1e-9)
    normals = [c.wMc.rotation[:, 2] for c in allowed.contacts]  # facing each other, level
    np.testing.assert_allclose(normals[0], -normals[1], atol=1e-9)
    assert abs(normals[0][2]) < 1e-2
    # By hand: each pad carries half the weight by friction at mu / S = 0.25, so the
    # squeeze is m g / 2 / 0.25 = 5.886 N on each, the preload no joint sets.
    squeeze = 0.3 * 9.81 / 2 / 0.25
    assert [c.normal_force for c in allowed.contacts] == pytest.approx([squeeze] * 2, rel=1e-6)
    assert allowed.preload[0] == pytest.approx(squeeze, rel=1e-6)
    assert main(["budget", "--robot", str(FORK), "--passive-internal-forces", "allow"]) == 0
    assert "rely on a preload of 5.886 N" in capsys.readouterr().out
    assert main(["budget", "--robot", str(FORK)]) == 1
    assert "the squeeze between left and right" in capsys.readouterr().out
    centre = fork.place_object(fork.q_grasp).wMo
    box = RigidObject.box([0.05, 0.05, 0.055]).moved_to(centre)
    closing = robots.close_hand(fork, box)
    assert closing.stayed == ("left", "right")
    assert all(f.status is FingerStatus.RIGID and f.travel == 0.0 for f in closing.fingers)
    np.testing.assert_array_equal(closing.q, fork.q_open)
    assert closing.status is robots.ClosingStatus.CLOSED  # both pads touch the 55 mm box
    assert main(["budget", "--robot", str(FORK), "--object", "box:0.05,0.05,0.055"]) == 1
    assert "RIGID" in capsys.readouterr().out


@pytest.mark.sim
def test_mujoco_drops_the_box_the_rigid_fork_cannot_squeeze(fork):
    """Physics agrees with the default verdict: the torques of the forces that rely on the
    squeeze (allowed) do not make one, and the box falls out of the fork."""
    allowed = torque_budget(fork, fork.q_grasp, passive_internal_forces="allow")
    box = RigidObject.box([0.05, 0.05, 0.055]).moved_to(allowed.held.wMo)
    hold = statics.simulate_hold(fork, allowed, duration=1.0, obj=box)
    assert hold.status is not statics.HoldStatus.HELD
    assert torque_budget(fork, fork.q_grasp).status is BudgetStatus.SLIPS


def test_a_spec_without_fingertips_describes_but_does_not_budget(capsys):
    spec = spec_of("so101")
    del spec["fingertips"]
    bare = robots.from_spec(spec)
    assert bare.fingertips == ()
    with pytest.raises(statics.InvalidValueError, match="add \\[\\[fingertips\\]\\]"):
        torque_budget(bare, bare.q_grasp)
    with pytest.raises(statics.InvalidValueError, match="add \\[\\[fingertips\\]\\]"):
        robots.close_hand(bare, RigidObject.sphere(0.02))
