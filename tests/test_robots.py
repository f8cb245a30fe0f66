"""Robot assemblies, their default grasps and object placement."""

from __future__ import annotations

import coal
import example_robot_data
import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import linprog

import robots
import statics
from statics.exceptions import InvalidValueError, NonFiniteError, ShapeError, UnknownNameError
from statics.manipulator.torques import torque_map
from statics.model.contacts import tangent_frames

NAMES = ("panda", "allegro", "ur5_allegro", "so101", "z1", "g1_dex3")
#: The UR5 flange pose of the Allegro palm in ur5_allegro.toml.
tool0Mpalm = pin.SE3(
    np.array([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]]), np.array([0.0475, 0.0, 0.0297])
)
SPHERE_HANDS = ("allegro", "ur5_allegro")


def world_poses(assembly: robots.Assembly, q: np.ndarray) -> tuple[pin.Data, pin.GeometryData]:
    data = assembly.model.createData()
    geometry_data = assembly.collision_model.createData()
    pin.framesForwardKinematics(assembly.model, data, q)
    pin.updateGeometryPlacements(assembly.model, data, assembly.collision_model, geometry_data)
    return data, geometry_data


def distance(shape_a, wMa: pin.SE3, shape_b, wMb: pin.SE3) -> float:
    """coal's distance between two shapes (negative when they overlap)."""
    return coal.distance(
        shape_a,
        coal.Transform3s(wMa.rotation, wMa.translation),
        shape_b,
        coal.Transform3s(wMb.rotation, wMb.translation),
        coal.DistanceRequest(),
        coal.DistanceResult(),
    )


def finger_of(name: str) -> int | None:
    """Allegro finger number (0 index, 1 middle, 2 ring, 3 thumb) of a hand geometry."""
    if not name.startswith("link_"):
        return None
    return int(float(name.split("_")[1])) // 4


def is_hand(name: str) -> bool:
    return name.startswith(("palm_link", "link_"))


#: Geometry pairs that touch where the hand sits on the UR5 flange.
MOUNT = ({"palm_link_0", "wrist_3_link_0"}, {"palm_link_0", "ee_link_0"})


def test_available_names():
    assert robots.available() == NAMES


@pytest.mark.parametrize("name", NAMES)
def test_assembly_is_complete_and_consistent(assemblies, name):
    assembly = assemblies[name]
    model = assembly.model
    assert assembly.name == name
    assert assembly.collision_model.ngeoms > 0
    assert assembly.visual_model.ngeoms > 0
    for tip in assembly.fingertips:
        assert model.existFrame(tip.frame)
        assert model.getFrameId(tip.frame) == tip.frame_id
        assert tip.closing_direction.shape == (model.nv,)
        unit = 1.0 if tip.can_close else 0.0  # rigid: so101's and z1's fixed jaws
        assert np.linalg.norm(tip.closing_direction) == pytest.approx(unit)
        assert tip.can_close == (tip.name != "fixed_jaw")
        own = [model.joints[model.getJointId(j)].idx_v for j in tip.joints]
        others = np.delete(tip.closing_direction, own)
        np.testing.assert_array_equal(others, 0.0)
    assert assembly.effort_limits.shape == (model.nv,)
    assert np.all(np.isfinite(assembly.effort_limits))
    assert np.all(assembly.effort_limits > 0.0)
    assert len(assembly.limits_source) == model.nv
    for q in (assembly.q_grasp, assembly.q_open):
        assert q.shape == (model.nq,)
        assert np.all(q >= model.lowerPositionLimit)
        assert np.all(q <= model.upperPositionLimit)
    for array in (
        assembly.effort_limits,
        assembly.q_grasp,
        assembly.fingertips[0].closing_direction,
    ):
        with pytest.raises(ValueError):
            array[0] = 1.0


def test_documented_effort_limits(assemblies):
    panda = assemblies["panda"]
    np.testing.assert_array_equal(panda.effort_limits, [87.0] * 4 + [12.0] * 3 + [70.0, 70.0])
    assert "Franka Hand" in panda.limits_source[-1]
    allegro = assemblies["allegro"]
    assert example_robot_data.load("allegro_right_hand").model.effortLimit[0] == 15.0
    np.testing.assert_array_equal(allegro.effort_limits, np.full(16, 0.7))
    assert all("Wonik" in source for source in allegro.limits_source)
    ur5_allegro = assemblies["ur5_allegro"]
    np.testing.assert_array_equal(ur5_allegro.effort_limits, [150.0] * 3 + [28.0] * 3 + [0.7] * 16)
    assert "Universal Robots" in ur5_allegro.limits_source[0]


def test_unknown_robot_lists_available_names():
    with pytest.raises(UnknownNameError) as caught:
        robots.load("pand")
    assert caught.value.available == robots.available()
    assert "panda" in caught.value.close_matches
    assert "ur5_allegro" in str(caught.value)


def test_effort_limit_overrides(assemblies):
    allegro = assemblies["allegro"]
    loaded = robots.load("allegro", effort_limits=np.full(16, 1.5))
    np.testing.assert_array_equal(loaded.effort_limits, 1.5)
    assert set(loaded.limits_source) == {"user override"}
    one = allegro.with_effort_limits({"joint_13.0": 2.0}, source="bench test")
    index = allegro.model.joints[allegro.model.getJointId("joint_13.0")].idx_v
    expected = np.full(16, 0.7)
    expected[index] = 2.0
    np.testing.assert_array_equal(one.effort_limits, expected)
    assert one.limits_source[index] == "bench test"
    assert one.limits_source[0] == allegro.limits_source[0]
    np.testing.assert_array_equal(allegro.effort_limits, 0.7)  # the original is untouched
    with pytest.raises(ShapeError):
        allegro.with_effort_limits(np.ones(15))
    with pytest.raises(InvalidValueError):
        allegro.with_effort_limits(np.zeros(16))
    with pytest.raises(NonFiniteError):
        allegro.with_effort_limits({"joint_0.0": np.nan})
    with pytest.raises(UnknownNameError):
        allegro.with_effort_limits({"joint_99.0": 1.0})


@pytest.mark.parametrize("name", SPHERE_HANDS)
def test_fingertip_spheres_come_from_the_collision_model(assemblies, name):
    assembly = assemblies[name]
    data, geometry_data = world_poses(assembly, assembly.q_grasp)
    for tip in assembly.fingertips:
        geometry_id = assembly.collision_model.getGeometryId(f"{tip.frame}_0")
        sphere = assembly.collision_model.geometryObjects[geometry_id].geometry
        assert isinstance(sphere, coal.Sphere)
        assert tip.radius == sphere.radius == 0.012
        np.testing.assert_allclose(
            geometry_data.oMg[geometry_id].translation,
            data.oMf[tip.frame_id].translation,
            atol=1e-12,
        )


def test_ur5_allegro_mount(assemblies):
    assembly = assemblies["ur5_allegro"]
    data, geometry_data = world_poses(assembly, assembly.q_grasp)
    model = assembly.model
    wMtool0 = data.oMf[model.getFrameId("tool0")]
    wMpalm = data.oMf[model.getFrameId("palm_link")]
    assert (wMtool0.actInv(wMpalm)).isApprox(tool0Mpalm, 1e-12)
    palm_box = assembly.collision_model.getGeometryId("palm_link_0")
    half_x = assembly.collision_model.geometryObjects[palm_box].geometry.halfSide[0]
    back_face_centre = geometry_data.oMg[palm_box].act(np.array([-half_x, 0.0, 0.0]))
    np.testing.assert_allclose(back_face_centre, wMtool0.translation, atol=1e-9)
    np.testing.assert_allclose(wMpalm.rotation[:, 0], wMtool0.rotation[:, 2], atol=1e-12)
    arm = example_robot_data.load("ur5")
    hand = example_robot_data.load("allegro_right_hand")
    assert model.nv == arm.model.nv + hand.model.nv
    assert assembly.visual_model.ngeoms == arm.visual_model.ngeoms + hand.visual_model.ngeoms


def test_panda_pads_sit_on_the_rubber_tips(assemblies):
    assembly = assemblies["panda"]
    data, geometry_data = world_poses(assembly, assembly.q_grasp)
    points = []
    for tip, finger in zip(assembly.fingertips, ("panda_leftfinger", "panda_rightfinger")):
        rubber = assembly.collision_model.getGeometryId(f"{finger}_3")
        box = assembly.collision_model.geometryObjects[rubber].geometry
        wMpad = data.oMf[tip.frame_id]
        in_box = geometry_data.oMg[rubber].actInv(wMpad.translation)
        np.testing.assert_allclose(np.abs(in_box), [0.0, box.halfSide[1], 0.0], atol=1e-12)
        normal_in_box = geometry_data.oMg[rubber].rotation.T @ wMpad.rotation[:, 2]
        np.testing.assert_allclose(normal_in_box, [0.0, np.sign(in_box[1]), 0.0], atol=1e-12)
        assert tip.pad_size == pytest.approx((0.0175, 0.0185))
        points.append(wMpad.translation)
    opening = assembly.q_grasp[-2:].sum()
    inner_face_inset = 2 * (0.0152 / 2 - 0.00758)  # URDF rubber tip box
    assert np.linalg.norm(points[0] - points[1]) == pytest.approx(opening - inner_face_inset)


def test_panda_placement_is_a_box_between_opposed_pads(assemblies):
    assembly = assemblies["panda"]
    placement = robots.place_object(assembly, assembly.q_grasp)
    data, geometry_data = world_poses(assembly, assembly.q_grasp)
    assert isinstance(placement.shape, robots.Box)
    left, right = placement.contacts
    gap = np.linalg.norm(left.p_world - right.p_world)
    np.testing.assert_allclose(placement.shape.size, gap)
    assert 0.04 < gap < 0.06
    assert left.n_world @ right.n_world == pytest.approx(-1.0, abs=1e-12)
    hand_y = data.oMf[assembly.model.getFrameId("panda_hand")].rotation[:, 1]
    assert abs(left.n_world @ hand_y) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(left.n_world, (right.p_world - left.p_world) / gap, atol=1e-12)
    np.testing.assert_allclose(
        placement.wMo.translation, (left.p_world + right.p_world) / 2, rtol=0, atol=1e-15
    )
    assert placement.fit_rms == pytest.approx(0.0, abs=1e-12)
    for contact in placement.contacts:
        assert contact.fMc.isIdentity(1e-12)
        wMc = data.oMf[contact.frame_id] * contact.fMc
        assert (placement.wMo * contact.oMc).isApprox(wMc, 1e-12)
        np.testing.assert_allclose(wMc.translation, contact.p_world, atol=1e-12)
    cube = coal.Box(*placement.shape.size)
    for geometry_id, geometry in enumerate(assembly.collision_model.geometryObjects):
        gap_to_cube = distance(
            geometry.geometry, geometry_data.oMg[geometry_id], cube, placement.wMo
        )
        if geometry.name.endswith("finger_3"):  # the rubber tips touch it
            assert abs(gap_to_cube) < 1e-6
        else:
            assert gap_to_cube > 1e-3, geometry.name


def test_pads_facing_away_from_each_other_are_refused_as_an_inside_grasp(assemblies):
    """Pads 40 mm apart pushing outward (as inside a ring): in force closure, no cube to place."""
    tips = assemblies["panda"].fingertips
    normals = np.array([[0.0, -1.0, 0.0], [0.0, 1.0, 0.0]])
    points = 0.02 * normals
    rotations = tangent_frames(normals)
    outward = np.array([pin.SE3(R, p).homogeneous for R, p in zip(rotations, points)])
    contacts = [
        statics.Contact.from_point_normal(p, n, "soft", 0.5, 0.005) for p, n in zip(points, normals)
    ]
    assert statics.two_soft_finger_closure(*contacts).sense is statics.TwoFingerSense.SPREAD
    with pytest.raises(InvalidValueError, match="inside grasp") as error:
        robots.placement.place_box(tips, outward)
    assert error.value.value == pytest.approx(-0.04, abs=1e-15)
    # The same pads turned to face each other hold a 40 mm cube.
    inward = tangent_frames(-normals)
    facing = robots.placement.place_box(
        tips, np.array([pin.SE3(R, p).homogeneous for R, p in zip(inward, points)])
    )
    np.testing.assert_allclose(facing.shape.size, 0.04, atol=1e-15)


@pytest.mark.parametrize("name", SPHERE_HANDS)
def test_sphere_placement_on_the_default_grasp(assemblies, name):
    assembly = assemblies[name]
    placement = robots.place_object(assembly, assembly.q_grasp)
    data, geometry_data = world_poses(assembly, assembly.q_grasp)
    assert isinstance(placement.shape, robots.Sphere)
    radius = placement.shape.radius
    assert 0.02 <= radius <= 0.08
    centre = placement.wMo.translation
    assert placement.fit_rms < 1e-9
    for tip, contact in zip(assembly.fingertips, placement.contacts):
        assert contact.name == tip.name
        assert np.linalg.norm(contact.p_world - centre) == pytest.approx(radius, abs=1e-12)
        np.testing.assert_allclose(contact.n_world, (centre - contact.p_world) / radius, atol=1e-12)
        tip_centre = data.oMf[tip.frame_id].translation
        np.testing.assert_allclose(
            tip_centre, contact.p_world - tip.radius * contact.n_world, atol=1e-9
        )
        wMc = data.oMf[contact.frame_id] * contact.fMc
        np.testing.assert_allclose(wMc.translation, contact.p_world, atol=1e-12)
        np.testing.assert_allclose(wMc.rotation[:, 2], contact.n_world, atol=1e-12)
        assert (placement.wMo * contact.oMc).isApprox(wMc, 1e-12)
    # The thumb opposes the three fingers.
    normals = np.array([contact.n_world for contact in placement.contacts])
    fingers_mean = normals[:3].mean(axis=0)
    assert normals[3] @ fingers_mean / np.linalg.norm(fingers_mean) < -0.9
    # The object touches the fingertip spheres and nothing else.
    ball = coal.Sphere(radius)
    frame_names = {tip.frame for tip in assembly.fingertips}
    for geometry_id, geometry in enumerate(assembly.collision_model.geometryObjects):
        gap = distance(geometry.geometry, geometry_data.oMg[geometry_id], ball, placement.wMo)
        if assembly.model.frames[geometry.parentFrame].name in frame_names:
            assert abs(gap) < 1e-9
        else:
            assert gap > 1e-3, geometry.name


@pytest.mark.parametrize("name", SPHERE_HANDS)
def test_default_grasp_has_no_self_collision(assemblies, name):
    """Fingers clear each other, and the hand clears the arm (but for the mount)."""
    assembly = assemblies[name]
    _, geometry_data = world_poses(assembly, assembly.q_grasp)
    objects = list(assembly.collision_model.geometryObjects)
    gaps = []
    for i, a in enumerate(objects):
        for j in range(i + 1, len(objects)):
            b = objects[j]
            fingers = finger_of(a.name), finger_of(b.name)
            if None in fingers:
                checked = is_hand(a.name) != is_hand(b.name) and {a.name, b.name} not in MOUNT
            else:
                checked = fingers[0] != fingers[1]
            if checked:
                gaps.append(
                    distance(a.geometry, geometry_data.oMg[i], b.geometry, geometry_data.oMg[j])
                )
    assert len(gaps) >= 6 * 5 * 5  # at least the finger-finger pairs
    assert min(gaps) > 1e-3


def test_default_grasps_are_not_singular(assemblies):
    panda = assemblies["panda"]
    J = pin.computeFrameJacobian(
        panda.model,
        panda.model.createData(),
        panda.q_grasp,
        panda.model.getFrameId("panda_hand_tcp"),
        pin.LOCAL,
    )[:, :7]
    assert np.linalg.svd(J, compute_uv=False)[-1] > 0.05
    ur5 = assemblies["ur5_allegro"]
    J = pin.computeFrameJacobian(
        ur5.model, ur5.model.createData(), ur5.q_grasp, ur5.model.getFrameId("palm_link"), pin.LOCAL
    )[:, :6]
    assert np.linalg.svd(J, compute_uv=False)[-1] > 0.05
    for assembly in (assemblies["allegro"], ur5):
        data = assembly.model.createData()
        pin.computeJointJacobians(assembly.model, data, assembly.q_grasp)
        pin.updateFramePlacements(assembly.model, data)
        for tip in assembly.fingertips:
            columns = [
                assembly.model.joints[assembly.model.getJointId(j)].idx_v for j in tip.joints
            ]
            J = pin.getFrameJacobian(assembly.model, data, tip.frame_id, pin.LOCAL_WORLD_ALIGNED)
            assert np.linalg.svd(J[:3, columns], compute_uv=False)[-1] > 0.01  # [m/rad]


@pytest.mark.parametrize("name", NAMES)
def test_gravity_torques_at_the_default_grasp_are_moderate(assemblies, name):
    assembly = assemblies[name]
    g = pin.computeGeneralizedGravity(assembly.model, assembly.model.createData(), assembly.q_grasp)
    assert np.all(np.abs(g) < 0.3 * assembly.effort_limits)


#: so101's two point contacts leave the moment about the line through them unresisted
#: (rank 5): its tilted moving jaw makes that row 1e-17 inconsistent, which HiGHS rejects.
@pytest.mark.parametrize("name", [name for name in NAMES if name != "so101"])
def test_default_grasp_holds_a_300_g_object(assemblies, name):
    """An LP finds point-contact forces (mu = 0.5, 8-edge inner pyramids, f_z >= 0.5 N)
    balancing 0.3 kg with every joint below half its effort limit."""
    assembly = assemblies[name]
    model = assembly.model
    placement = robots.place_object(assembly, assembly.q_grasp)
    contacts = placement.contacts
    k = len(contacts)
    basis = np.eye(6)[:, :3]
    G = np.hstack([contact.oMc.toDualActionMatrix() @ basis for contact in contacts])
    w_ext = np.concatenate([placement.wMo.rotation.T @ (0.3 * model.gravity.linear), np.zeros(3)])
    T = torque_map(
        model,
        model.createData(),
        assembly.q_grasp,
        [contact.frame_id for contact in contacts],
        [contact.fMc for contact in contacts],
        [basis] * k,
    )
    g = pin.computeGeneralizedGravity(model, model.createData(), assembly.q_grasp)
    limits = 0.5 * assembly.effort_limits
    angles = np.linspace(0.0, 2.0 * np.pi, 8, endpoint=False)
    edges = np.column_stack([np.cos(angles), np.sin(angles), np.full(8, -0.5 * np.cos(np.pi / 8))])
    A_ub = np.vstack([T, -T, np.kron(np.eye(k), edges), -np.kron(np.eye(k), [0.0, 0.0, 1.0])])
    b_ub = np.concatenate([limits - g, limits + g, np.zeros(8 * k), np.full(k, -0.5)])
    result = linprog(
        np.zeros(3 * k), A_ub=A_ub, b_ub=b_ub, A_eq=G, b_eq=-w_ext, bounds=(None, None)
    )
    assert result.status == 0, result.message
    np.testing.assert_allclose(G @ result.x, -w_ext, atol=1e-8)
    assert np.all(np.abs(g + T @ result.x) <= limits + 1e-8)


@pytest.mark.parametrize("name", NAMES)
def test_closing_directions_close_and_q_open_is_open(assemblies, name):
    assembly = assemblies[name]
    model = assembly.model
    placement = robots.place_object(assembly, assembly.q_grasp)
    centre = placement.wMo.translation

    def tip_distances(q: np.ndarray) -> np.ndarray:
        data = model.createData()
        pin.framesForwardKinematics(model, data, q)
        return np.array(
            [
                np.linalg.norm(data.oMf[tip.frame_id].translation - centre)
                for tip in assembly.fingertips
            ]
        )

    at_grasp = tip_distances(assembly.q_grasp)
    for i, tip in enumerate(assembly.fingertips):
        closed = tip_distances(pin.integrate(model, assembly.q_grasp, 1e-3 * tip.closing_direction))
        if tip.name == "fixed_jaw":  # rigid: it stays
            assert not tip.can_close and tip.joints == ()
            assert closed[i] == pytest.approx(at_grasp[i], abs=1e-12)
        else:
            assert closed[i] < at_grasp[i] - 1e-6, tip.name
    opened = tip_distances(assembly.q_open)
    assert np.all(opened >= at_grasp - 1e-12)  # no fingertip closer
    for i, tip in enumerate(assembly.fingertips):
        joints = [model.joints[model.getJointId(j)].idx_q for j in tip.joints]
        moved = np.any(assembly.q_open[joints] != assembly.q_grasp[joints])
        if moved and tip.name != "fixed_jaw":
            assert opened[i] > at_grasp[i] + 5e-3, tip.name


def test_placement_errors(assemblies):
    allegro = assemblies["allegro"]
    with pytest.raises(InvalidValueError, match="at least 2"):
        robots.place_object(allegro, allegro.q_grasp, fingertips=["index"])
    with pytest.raises(UnknownNameError):
        robots.place_object(allegro, allegro.q_grasp, fingertips=["index", "pinky"])
    with pytest.raises(InvalidValueError):
        robots.place_object(allegro, allegro.q_grasp, fingertips=["index"] * 4)
    with pytest.raises(ShapeError):
        robots.place_object(allegro, allegro.q_grasp[:-1])
    panda = assemblies["panda"]
    with pytest.raises(InvalidValueError, match="at least 2"):
        robots.place_object(panda, panda.q_grasp, fingertips=["left"])
    closed = np.array(panda.q_grasp)
    closed[-2:] = 0.0  # the rubber faces overlap by 0.02 mm each
    with pytest.raises(InvalidValueError, match="gap"):
        robots.place_object(panda, closed)


def test_an_open_hand_gives_no_object(assemblies):
    """Straight fingers: the four tips lie nearly on one plane, and the sphere through them
    is metres wide (12.9 m at q = 0); the placement refuses it instead."""
    allegro = assemblies["allegro"]
    for q in (pin.neutral(allegro.model), allegro.q_open):
        with pytest.raises(InvalidValueError, match="hand open"):
            robots.place_object(allegro, q)
    with pytest.raises(InvalidValueError, match="hand open"):
        robots.place_object(allegro, allegro.q_open, fingertips=["index", "middle", "ring"])


@pytest.mark.parametrize("tips", [("index", "thumb"), ("index", "middle", "thumb")])
def test_two_and_three_fingertips_place_the_sphere_through_them(assemblies, tips):
    """Two tips: the sphere centred between them; three: the circle through them (its centre
    in their plane). Each tip sphere touches the object along the line to its centre."""
    allegro = assemblies["allegro"]
    full = robots.place_object(allegro, allegro.q_grasp)
    placement = robots.place_object(allegro, allegro.q_grasp, fingertips=list(tips))
    data = allegro.model.createData()
    pin.framesForwardKinematics(allegro.model, data, allegro.q_grasp)
    centre, radius = placement.wMo.translation, placement.shape.radius
    for contact in placement.contacts:
        tip_centre = data.oMf[contact.frame_id].translation
        assert np.linalg.norm(tip_centre - centre) == pytest.approx(radius + 0.012, abs=1e-12)
        np.testing.assert_allclose(contact.n_world, (centre - contact.p_world) / radius, atol=1e-12)
    tip_centres = np.array([data.oMf[allegro.fingertip(t).frame_id].translation for t in tips])
    if len(tips) == 3:  # the centre of the circle through them: in their plane
        normal = np.cross(tip_centres[1] - tip_centres[0], tip_centres[2] - tip_centres[0])
        assert (centre - tip_centres[0]) @ normal == pytest.approx(0.0, abs=1e-15)
        assert radius <= full.shape.radius + 1e-12  # a circle of the full sphere
    else:
        np.testing.assert_allclose(centre, tip_centres.mean(axis=0), atol=1e-15)


def test_fit_sphere_recovers_a_sphere_and_rejects_degenerate_points(rng):
    directions = rng.normal(size=(6, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    centre = np.array([0.1, -0.2, 0.3])
    centre_fit, radius, rms = robots.fit_sphere(centre + 0.05 * directions)
    np.testing.assert_allclose(centre_fit, centre, atol=1e-12)
    assert radius == pytest.approx(0.05, abs=1e-12)
    assert rms < 1e-12
    noisy = centre + 0.05 * directions + rng.normal(scale=1e-3, size=(6, 3))
    assert robots.fit_sphere(noisy)[2] > 1e-5
    square = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], dtype=float)
    with pytest.raises(InvalidValueError, match="plane"):
        robots.fit_sphere(square)
    with pytest.raises(InvalidValueError, match="plane or line"):
        robots.fit_sphere(np.outer(np.arange(5.0), [1.0, 2.0, 3.0]))
    with pytest.raises(InvalidValueError, match="at least 4"):
        robots.fit_sphere(square[:3])
    with pytest.raises(InvalidValueError, match="object radius"):
        robots.fit_object_sphere(centre + 0.01 * directions, tip_radius=0.012)
    _, object_radius, _ = robots.fit_object_sphere(centre + 0.05 * directions, tip_radius=0.012)
    assert object_radius == pytest.approx(0.038, abs=1e-12)
