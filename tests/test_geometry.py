"""Objects and contact detection with coal, against closed-form geometry."""

import coal
import numpy as np
import pinocchio as pin
import pytest

import robots
import statics
from statics.exceptions import InvalidValueError, MeshError, ShapeError, UnknownNameError
from statics.geometry import (
    DEFAULT_TOLERANCE,
    ContactStatus,
    DetectionStatus,
    RigidObject,
    ShapeKind,
    detect_contacts,
)
from statics.geometry.objects import DEFAULT_DENSITY
from statics.manipulator.budget import torque_budget
from statics.model.contacts import tangent_frames
from statics.types import FingerContact, HeldObject

TOL = DEFAULT_TOLERANCE


def rotation_about(axis, angle):
    return pin.AngleAxis(angle, np.asarray(axis, float) / np.linalg.norm(axis)).matrix()


def frame_with_z(u, twist):
    """A rotation whose z column is u, turned by ``twist`` about u."""
    return rotation_about(u, twist) @ tangent_frames(u)


@pytest.fixture(scope="module")
def index_tip(assemblies):
    """Allegro at q_open: index tip centre c, radius r, outward direction u along the finger."""
    asm = assemblies["allegro"]
    data = asm.model.createData()
    pin.framesForwardKinematics(asm.model, data, asm.q_open)
    tip = asm.fingertip("index")
    c = data.oMf[tip.frame_id].translation.copy()
    distal = asm.model.frames[asm.model.getFrameId("link_3.0")]
    u = c - data.oMi[distal.parentJoint].translation
    return asm, tip, c, tip.radius, u / np.linalg.norm(u)


def analytic_object(kind, c, r, u, gap):
    """An object whose nearest point to the tip sphere (c, r) is c + (r + gap) u, normal u."""
    R = frame_with_z(u, 0.7)
    x, y = R[:, 0], R[:, 1]
    if kind == "sphere":
        return RigidObject.sphere(0.03, pin.SE3(R, c + (r + gap + 0.03) * u))
    if kind == "box":  # face -z of the box towards the tip, tip off the face centre
        centre = c + (r + gap + 0.02) * u + 0.011 * x - 0.007 * y
        return RigidObject.box([0.06, 0.05, 0.04], pin.SE3(R, centre))
    # cylinder with its axis along x, its side towards the tip
    R_cyl = np.column_stack([u, np.cross(x, u), x])
    centre = c + (r + gap + 0.025) * u - 0.013 * x
    return RigidObject.cylinder(0.025, 0.08, pin.SE3(R_cyl, centre))


@pytest.mark.parametrize("gap", [0.0, 0.5 * TOL, -0.5 * TOL])
@pytest.mark.parametrize("kind", ["sphere", "box", "cylinder"])
def test_sphere_fingertip_contact_equals_the_closed_form(index_tip, kind, gap):
    asm, tip, c, r, u = index_tip
    obj = analytic_object(kind, c, r, u, gap)
    det = detect_contacts(asm, asm.q_open, obj)
    assert det.status is DetectionStatus.CONTACT
    assert det.link_contacts == ()
    (contact,) = det.contacts
    assert (contact.name, contact.frame, contact.geometry) == ("index", tip.frame, "link_3.0_tip_0")
    assert contact.on_fingertip and contact.status is ContactStatus.TOUCHING
    p = c + (r + gap) * u
    np.testing.assert_allclose(contact.p_world, p, atol=1e-6)
    np.testing.assert_allclose(contact.n_world, u, atol=1e-6)
    assert contact.distance == pytest.approx(gap, abs=1e-9)
    assert det.distances["index"] == pytest.approx(gap, abs=1e-9)
    assert all(det.distances[name] > TOL for name in ("middle", "ring", "thumb"))
    data = asm.model.createData()
    pin.framesForwardKinematics(asm.model, data, asm.q_open)
    wMc = data.oMf[tip.frame_id] * contact.fMc
    np.testing.assert_allclose(wMc.translation, p, atol=1e-6)
    np.testing.assert_allclose(wMc.rotation, tangent_frames(u), atol=1e-6)
    np.testing.assert_allclose(contact.oMc.translation, obj.wMo.actInv(p), atol=1e-6)
    np.testing.assert_allclose(contact.oMc.rotation[:, 2], obj.wMo.rotation.T @ u, atol=1e-6)


def test_penetration_beyond_the_tolerance_is_flagged(index_tip):
    asm, _, c, r, u = index_tip
    det = detect_contacts(asm, asm.q_open, analytic_object("sphere", c, r, u, -3e-3))
    assert det.status is DetectionStatus.PENETRATION
    (contact,) = det.contacts
    assert contact.status is ContactStatus.PENETRATING
    assert contact.distance == pytest.approx(-3e-3, abs=1e-9)
    np.testing.assert_allclose(contact.p_world, c + (r - 3e-3) * u, atol=1e-6)


def test_gap_just_beyond_the_tolerance_is_no_contact(index_tip):
    asm, _, c, r, u = index_tip
    obj = analytic_object("box", c, r, u, 1.5 * TOL)
    det = detect_contacts(asm, asm.q_open, obj)
    assert det.status is DetectionStatus.NO_CONTACT and det.contacts == ()
    assert det.distances["index"] == pytest.approx(1.5 * TOL, abs=1e-9)
    assert (
        detect_contacts(asm, asm.q_open, obj, tolerance=2 * TOL).status is DetectionStatus.CONTACT
    )


def test_object_out_of_reach_gives_no_contacts_and_a_status(assemblies):
    asm = assemblies["ur5_allegro"]
    data = asm.model.createData()
    pin.framesForwardKinematics(asm.model, data, asm.q_grasp)
    centre = data.oMf[asm.fingertip("index").frame_id].translation + np.array([0.0, 0.0, 2.0])
    det = detect_contacts(asm, asm.q_grasp, RigidObject.sphere(0.05, pin.SE3(np.eye(3), centre)))
    assert det.status is DetectionStatus.NO_CONTACT
    assert det.contacts == () and det.link_contacts == () and det.held.contacts == ()
    for tip in asm.fingertips:  # the tip sphere is the tip body's nearest geometry up there
        gap = np.linalg.norm(data.oMf[tip.frame_id].translation - centre) - tip.radius - 0.05
        assert 1.0 < det.distances[tip.name] <= gap + 1e-9
    with pytest.raises(InvalidValueError):
        torque_budget(asm, asm.q_grasp, held=det.held)


def test_palm_contact_is_reported_as_a_link_contact_usable_in_the_budget(assemblies):
    """A sphere on the back of the palm box: point and normal from the box geometry."""
    asm = assemblies["allegro"]
    (palm,) = [g for g in asm.collision_model.geometryObjects if g.name == "palm_link_0"]
    data = asm.model.createData()
    pin.framesForwardKinematics(asm.model, data, asm.q_grasp)
    wMb = data.oMi[palm.parentJoint] * palm.placement
    half = palm.geometry.halfSide
    back = -wMb.rotation[:, 0]  # the palm normal is +x; the back face is at -x
    p = wMb.translation + half[0] * back + 0.3 * half[1] * wMb.rotation[:, 1]
    obj = RigidObject.sphere(0.02, pin.SE3(np.eye(3), p + (0.02 + 0.2 * TOL) * back), mass=0.2)
    det = detect_contacts(asm, asm.q_grasp, obj)
    assert det.status is DetectionStatus.LINK_CONTACT and det.contacts == ()
    (contact,) = det.link_contacts
    assert (contact.name, contact.link, contact.on_fingertip) == ("palm_link", "palm_link", False)
    np.testing.assert_allclose(contact.p_world, p + 0.2 * TOL * back, atol=1e-6)
    np.testing.assert_allclose(contact.n_world, back, atol=1e-6)
    b = torque_budget(asm, asm.q_grasp, held=det.held_with_links, object_mass=obj.mass)
    np.testing.assert_allclose(b.tau_grasp, 0.0, atol=1e-12)  # the palm is fixed to the world


def test_object_inside_the_panda_hand_mesh_is_a_penetrating_link_contact(assemblies):
    asm = assemblies["panda"]
    data = asm.model.createData()
    pin.framesForwardKinematics(asm.model, data, asm.q_grasp)
    hand = data.oMf[asm.model.getFrameId("panda_hand")]
    det = detect_contacts(asm, asm.q_grasp, RigidObject.sphere(0.02, hand))
    assert det.status is DetectionStatus.PENETRATION and det.contacts == ()
    by_link = {c.link: c for c in det.link_contacts}
    assert "panda_hand" in by_link and not by_link["panda_hand"].on_fingertip
    for c in det.link_contacts:  # fixed to the link, at the reported world point and normal
        wMc = data.oMf[c.frame_id] * c.fMc
        np.testing.assert_allclose(wMc.translation, c.p_world, atol=1e-12)
        np.testing.assert_allclose(wMc.rotation[:, 2], c.n_world, atol=1e-12)
        assert c.status is ContactStatus.PENETRATING and c.distance < -TOL


def hand_made_held(asm, q, placement):
    """Contacts at the placement's analytic points and normals, fixed to the fingertip frames."""
    data = asm.model.createData()
    pin.framesForwardKinematics(asm.model, data, q)
    contacts = []
    for tip in asm.fingertips:
        wMf = data.oMf[tip.frame_id]
        if isinstance(placement.shape, robots.Sphere):
            u = placement.wMo.translation - wMf.translation
            u /= np.linalg.norm(u)
            p = placement.wMo.translation - placement.shape.radius * u
        else:  # pad: its frame origin is the face centre, z the closing direction
            u, p = wMf.rotation[:, 2], wMf.translation
        wMc = pin.SE3(tangent_frames(u), p)
        contacts.append(FingerContact(tip.frame, tip.frame_id, wMf.actInv(wMc), tip.name))
    return HeldObject(placement.wMo, tuple(contacts))


@pytest.mark.parametrize("name", ["allegro", "panda"])
def test_budget_on_detected_contacts_equals_budget_on_hand_made_contacts(assemblies, name):
    """Panda: two boxes touching exactly, where coal's GJK normal alone is off by ~7e-6 rad."""
    asm = assemblies[name]
    placement = asm.place_object(asm.q_grasp)
    if name == "panda":
        obj = RigidObject.box(placement.shape.size)
    else:
        obj = RigidObject.sphere(placement.shape.radius)
    det = detect_contacts(asm, asm.q_grasp, obj.moved_to(placement.wMo))
    assert det.status is DetectionStatus.CONTACT
    assert [c.name for c in det.contacts] == [tip.name for tip in asm.fingertips]
    detected = torque_budget(asm, asm.q_grasp, held=det.held, object_mass=0.3)
    by_hand = torque_budget(asm, asm.q_grasp, held=hand_made_held(asm, asm.q_grasp, placement))
    assert detected.status is by_hand.status is statics.BudgetStatus.OK
    np.testing.assert_allclose(detected.tau, by_hand.tau, atol=1e-6)
    np.testing.assert_allclose(detected.forces.forces, by_hand.forces.forces, atol=1e-6)
    assert detected.capacity.value == pytest.approx(by_hand.capacity.value, rel=1e-6)


def test_volumes_masses_and_centres_of_mass():
    R, (x, y, z), (r, h) = 0.04, (0.1, 0.2, 0.05), (0.03, 0.12)
    expected = {
        ShapeKind.SPHERE: (RigidObject.sphere(R), 4.0 / 3.0 * np.pi * R**3),
        ShapeKind.BOX: (RigidObject.box([x, y, z]), x * y * z),
        ShapeKind.CYLINDER: (RigidObject.cylinder(r, h), np.pi * r**2 * h),
        ShapeKind.CAPSULE: (RigidObject.capsule(r, h), np.pi * r**2 * h + 4 / 3 * np.pi * r**3),
    }
    for kind, (obj, volume) in expected.items():
        assert obj.kind is kind
        assert obj.volume == pytest.approx(volume, rel=1e-12)
        assert obj.mass == pytest.approx(DEFAULT_DENSITY * volume, rel=1e-12)
        np.testing.assert_array_equal(obj.com, 0.0)
    sphere_volume = expected[ShapeKind.SPHERE][1]
    assert RigidObject.sphere(R, density=500.0).mass == pytest.approx(500.0 * sphere_volume)
    assert RigidObject.box([x, y, z], mass=1.5).mass == 1.5
    wMs = pin.SE3(rotation_about([1, 2, 3], 0.4), np.array([0.1, -0.2, 0.3]))
    moved = RigidObject.cylinder(r, h, wMs, com=[0.0, 0.0, 0.01])
    np.testing.assert_allclose(moved.wMo.translation, wMs.act(np.array([0.0, 0.0, 0.01])))
    target = pin.SE3(rotation_about([0, 1, 0], 1.0), np.array([1.0, 2.0, 3.0]))
    np.testing.assert_allclose(moved.moved_to(target).wMo.homogeneous, target.homogeneous)


def cube_corners(side, centre):
    return np.array(centre) + side * (np.indices((2, 2, 2)).reshape(3, -1).T - 0.5)


def write_ascii_stl(path, corners):
    """An ASCII STL of the cube with these 8 corners (faces as two triangles each)."""
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    lines = ["solid cube"]
    for a, b, c, d in faces:
        for tri in ((a, b, c), (a, c, d)):
            lines += ["facet normal 0 0 0", "outer loop"]
            lines += [f"vertex {v[0]:.9f} {v[1]:.9f} {v[2]:.9f}" for v in corners[list(tri)]]
            lines += ["endloop", "endfacet"]
    path.write_text("\n".join([*lines, "endsolid cube", ""]))


def test_convex_hull_from_vertices_and_from_a_mesh_file(tmp_path, rng):
    side, centre = 0.04, np.array([0.01, -0.02, 0.03])
    corners = cube_corners(side, centre)
    inside = centre + 0.3 * side * rng.uniform(-1, 1, (20, 3))
    hull = RigidObject.convex(np.vstack([corners, inside]))
    stl = tmp_path / "cube.stl"
    write_ascii_stl(stl, corners)
    mesh = RigidObject.from_mesh(stl, mass=0.2)
    parsed = RigidObject.parse(f"mesh:{stl}")
    for obj in (hull, mesh, parsed):
        assert obj.kind is ShapeKind.CONVEX
        assert obj.volume == pytest.approx(side**3, rel=1e-6)  # STL vertices are float32
        np.testing.assert_allclose(obj.com, centre, atol=1e-9)
        # a sphere of radius 0.01 facing the +x face, 2 mm away
        probe = pin.SE3(np.eye(3), centre + np.array([side / 2 + 0.012, 0.005, -0.004]))
        near = obj.proximity(coal.Sphere(0.01), probe)
        assert near.distance == pytest.approx(0.002, abs=1e-8)
        face_point = centre + np.array([side / 2, 0.005, -0.004])
        np.testing.assert_allclose(near.p_object, face_point, atol=1e-6)
        np.testing.assert_allclose(near.normal, [-1.0, 0.0, 0.0], atol=1e-6)
    assert mesh.mass == 0.2 and "cube.stl" in mesh.description
    assert RigidObject.from_mesh(stl, scale=2.0).volume == pytest.approx(8 * side**3, rel=1e-6)


def test_parse_shape_strings():
    assert RigidObject.parse("sphere:0.04").size == (0.04,)
    assert RigidObject.parse(" Box:0.1,0.2,0.3 ").size == (0.1, 0.2, 0.3)
    cylinder = RigidObject.parse("cylinder:0.03,0.1", mass=0.4)
    assert (cylinder.kind, cylinder.size, cylinder.mass) == (ShapeKind.CYLINDER, (0.03, 0.1), 0.4)
    assert RigidObject.parse("capsule:0.02,0.05").kind is ShapeKind.CAPSULE


@pytest.mark.parametrize(
    ("make", "error"),
    [
        (lambda: RigidObject.sphere(-0.01), InvalidValueError),
        (lambda: RigidObject.sphere(np.nan), InvalidValueError),
        (lambda: RigidObject.box([0.1, -0.1, 0.1]), InvalidValueError),
        (lambda: RigidObject.box([0.1, 0.1]), ShapeError),
        (lambda: RigidObject.cylinder(0.1, 0.0), InvalidValueError),
        (lambda: RigidObject.capsule(-1.0, 0.1), InvalidValueError),
        (lambda: RigidObject.sphere(0.1, mass=-1.0), InvalidValueError),
        (lambda: RigidObject.sphere(0.1, density=0.0), InvalidValueError),
        (lambda: RigidObject.sphere(0.1, mass=1.0, density=1.0), InvalidValueError),
        (lambda: RigidObject.convex(np.eye(3)), InvalidValueError),
        (
            lambda: RigidObject.convex([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]),
            InvalidValueError,
        ),
        (lambda: RigidObject.parse("cone:0.1"), UnknownNameError),
        (lambda: RigidObject.parse("sphere"), InvalidValueError),
        (lambda: RigidObject.parse("sphere:abc"), InvalidValueError),
        (lambda: RigidObject.parse("box:0.1,0.2"), InvalidValueError),
        (lambda: RigidObject.parse("cylinder:0.1,-0.2"), InvalidValueError),
        (lambda: RigidObject.parse("mesh:/no/such/mesh.stl"), MeshError),
    ],
)
def test_bad_objects_raise_typed_errors(make, error):
    with pytest.raises(error):
        make()


def test_unreadable_mesh_file_raises_mesh_error(tmp_path):
    garbage = tmp_path / "garbage.stl"
    garbage.write_text("this is not a mesh\n")
    with pytest.raises(MeshError) as raised:
        RigidObject.from_mesh(garbage)
    assert raised.value.path == str(garbage) and isinstance(raised.value, statics.StaticsError)
    with pytest.raises(MeshError):
        RigidObject.from_mesh(tmp_path)  # a directory


def test_bad_detection_input_raises_typed_errors(assemblies):
    asm = assemblies["allegro"]
    obj = RigidObject.sphere(0.03)
    with pytest.raises(ShapeError):
        detect_contacts(asm, asm.q_grasp[:-1], obj)
    for tolerance in (0.0, -1e-3, np.inf):
        with pytest.raises(InvalidValueError):
            detect_contacts(asm, asm.q_grasp, obj, tolerance=tolerance)
