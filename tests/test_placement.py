"""Object placement against an independent computation: Pinocchio's forward kinematics,
``pin.SE3`` products, ``tangent_frames``, ``lstsq`` and the SVD, one fingertip at a time."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pinocchio as pin
import pytest

import robots
from robots import fitting
from robots.fingertips import ContactKind
from statics.exceptions import InvalidValueError
from statics.model.contacts import tangent_frames, unit_tangent_frames

TOL = 1e-12


def fingertip_poses(assembly, q, tips) -> list[pin.SE3]:
    data = assembly.model.createData()
    pin.framesForwardKinematics(assembly.model, data, q)
    return [pin.SE3(data.oMf[tip.frame_id]) for tip in tips]


def reference_sphere(tips, wMf):
    """Centre, object radius and world contact frames, by the module docstring's rules."""
    p = np.array([M.translation for M in wMf])
    if len(p) == 2:
        centre, rho = p.mean(axis=0), np.linalg.norm(p[1] - p[0]) / 2
    elif len(p) == 3:  # in their plane, equidistant from all three
        normal = np.cross(p[1] - p[0], p[2] - p[0])
        A = np.array([2 * (p[1] - p[0]), 2 * (p[2] - p[0]), normal])
        b = np.array([p[1] @ p[1] - p[0] @ p[0], p[2] @ p[2] - p[0] @ p[0], normal @ p[0]])
        centre = np.linalg.solve(A, b)
        rho = np.linalg.norm(p[0] - centre)
    else:  # 2 p.c + k = |p|^2 in the least-squares sense
        A = np.column_stack([2 * p, np.ones(len(p))])
        x = np.linalg.lstsq(A, np.sum(p**2, axis=1), rcond=None)[0]
        centre, rho = x[:3], np.sqrt(x[3] + x[:3] @ x[:3])
    radius = rho - tips[0].radius
    u = (p - centre) / np.linalg.norm(p - centre, axis=1, keepdims=True)
    wMc = [pin.SE3(tangent_frames(-ui), centre + radius * ui) for ui in u]
    return pin.SE3(np.eye(3), centre), radius, wMc


def reference_box(tips, wMf):
    """Object pose, size and world contact frames, by the module docstring's rules; an
    ``InvalidValueError`` names the rule that fails."""
    pads = [i for i, tip in enumerate(tips) if tip.kind is ContactKind.PAD]
    R0 = wMf[pads[0]].rotation
    n = R0[:, 2]
    if any(abs(wMf[i].rotation[:, 2] @ n) < np.cos(np.deg2rad(5.0)) for i in pads):
        raise InvalidValueError("pad normals . first pad normal", None, "")
    h = np.array([M.translation @ n for M in wMf])
    side = {i: int(wMf[i].rotation[:, 2] @ n < 0) for i in pads}
    faces = {s: np.mean([h[i] for i in pads if side[i] == s]) for s in set(side.values())}
    for i in range(len(tips)):
        if i not in side:
            near_far = faces.get(1) is not None and abs(h[i] - faces[1]) < abs(h[i] - faces[0])
            side[i] = 1 if len(faces) == 1 or near_far else 0
    normals = [n if side[i] == 0 else -n for i in range(len(tips))]
    points = np.array([M.translation + tip.radius * m for M, tip, m in zip(wMf, tips, normals)])
    if set(side.values()) != {0, 1}:
        raise InvalidValueError("fingertips on the box's faces", None, "")
    heights = points @ n
    low = np.mean([heights[i] for i in side if side[i] == 0])
    high = np.mean([heights[i] for i in side if side[i] == 1])
    gap = high - low
    if gap <= 0:
        raise InvalidValueError("gap between the pads [m]", None, "")
    tip_centres = np.array([M.translation for M in wMf])
    span = max(np.linalg.norm(a - b) for a in tip_centres for b in tip_centres)
    if gap > 2 * span:
        raise InvalidValueError("gap between the faces [m]", None, "")
    faces_of = np.array([low if side[i] == 0 else high for i in range(len(tips))])
    if np.sqrt(np.mean((heights - faces_of) ** 2)) > 0.1 * gap / 2:
        raise InvalidValueError("fingertip distance from the object surface (rms) [m]", None, "")
    x = R0[:, 0] - (R0[:, 0] @ n) * n
    x /= np.linalg.norm(x)
    wRo = np.column_stack([x, np.cross(n, x), n])
    mean = points.mean(axis=0)
    extent = np.zeros(2)
    for point, M, tip in zip(points, wMf, tips):
        half = np.zeros(2) if tip.pad_size is None else np.array(tip.pad_size) / 2
        reach = np.abs(wRo[:, :2].T @ M.rotation[:, :2]) @ half
        extent = np.maximum(extent, np.abs(wRo[:, :2].T @ (point - mean)) + reach)
    size = np.r_[np.maximum(2 * extent, gap), gap]
    wMo = pin.SE3(wRo, mean + ((low + high) / 2 - mean @ n) * n)
    wMc = [
        M if tip.kind is ContactKind.PAD else pin.SE3(tangent_frames(m), point)
        for M, tip, m, point in zip(wMf, tips, normals, points)
    ]
    return wMo, size, wMc


def assert_contacts(placement, tips, wMf, wMc):
    assert [c.name for c in placement.contacts] == [tip.name for tip in tips]
    for c, tip, M, C in zip(placement.contacts, tips, wMf, wMc):
        assert (c.frame, c.frame_id) == (tip.frame, tip.frame_id)
        assert type(c.frame_id) is int
        np.testing.assert_allclose(c.p_world, C.translation, rtol=0, atol=TOL)
        np.testing.assert_allclose(c.n_world, C.rotation[:, 2], rtol=0, atol=TOL)
        np.testing.assert_allclose(c.fMc.homogeneous, M.actInv(C).homogeneous, rtol=0, atol=TOL)
        oMc = placement.wMo.actInv(C)
        np.testing.assert_allclose(c.oMc.homogeneous, oMc.homogeneous, rtol=0, atol=TOL)


def perturbed(assembly, rng, scale):
    """``q_grasp`` with every joint moved by a normal draw of ``scale`` [rad or m]."""
    return np.asarray(assembly.q_grasp) + rng.normal(scale=scale, size=assembly.model.nq)


@pytest.mark.parametrize("name", ["allegro", "ur5_allegro"])
@pytest.mark.parametrize("fingertips", [None, ("index", "thumb"), ("thumb", "ring", "middle")])
def test_sphere_placement_equals_an_independent_fit(assemblies, rng, name, fingertips):
    assembly = assemblies[name]
    names = fingertips or [tip.name for tip in assembly.fingertips]
    tips = [assembly.fingertip(tip) for tip in names]
    for _ in range(30):
        q = perturbed(assembly, rng, 0.03)
        placement = robots.place_object(assembly, q, fingertips)
        wMf = fingertip_poses(assembly, q, tips)
        wMo, radius, wMc = reference_sphere(tips, wMf)
        assert isinstance(placement.shape, robots.Sphere)
        assert placement.shape.radius == pytest.approx(radius, rel=0, abs=TOL)
        assert placement.description == f"sphere r = {1e3 * radius:.1f} mm"
        np.testing.assert_allclose(placement.wMo.homogeneous, wMo.homogeneous, rtol=0, atol=TOL)
        assert_contacts(placement, tips, wMf, wMc)
        centres = np.array([M.translation for M in wMf])
        distances = np.linalg.norm(centres - wMo.translation, axis=1) - tips[0].radius
        assert placement.fit_rms == pytest.approx(
            np.sqrt(np.mean((distances - radius) ** 2)), rel=0, abs=TOL
        )


@pytest.mark.parametrize(("name", "scale"), [("panda", 0.02), ("z1", 0.02), ("g1_dex3", 0.005)])
def test_box_placement_equals_an_independent_fit_or_fails_the_same_rule(
    assemblies, rng, name, scale
):
    """Pads (panda, z1) and pads with spheres (g1_dex3's thumbs) at perturbed grasps:
    the same box, or the same rule broken."""
    assembly = assemblies[name]
    names = assembly.placement_fingertips or [tip.name for tip in assembly.fingertips]
    tips = [assembly.fingertip(tip) for tip in names]
    placed = 0
    for _ in range(30):
        q = perturbed(assembly, rng, scale)
        wMf = fingertip_poses(assembly, q, tips)
        try:
            wMo, size, wMc = reference_box(tips, wMf)
        except InvalidValueError as expected:
            with pytest.raises(InvalidValueError) as error:
                assembly.place_object(q)
            assert error.value.name == expected.name
            continue
        placement = assembly.place_object(q)
        np.testing.assert_allclose(placement.shape.size, size, rtol=0, atol=TOL)
        np.testing.assert_allclose(placement.wMo.homogeneous, wMo.homogeneous, rtol=0, atol=TOL)
        assert_contacts(placement, tips, wMf, wMc)
        cube = np.allclose(size, size[2])
        assert placement.description.startswith("cube" if cube else "box")
        placed += 1
    assert placed >= 10


def test_the_placement_hands_out_read_only_arrays_and_fresh_poses(assemblies):
    placement = assemblies["allegro"].place_object(assemblies["allegro"].q_grasp)
    contact = placement.contacts[0]
    for array in (contact.p_world, contact.n_world):
        with pytest.raises(ValueError):
            array[0] = 1.0
    before = contact.fMc.homogeneous
    contact.fMc.translation[:] = 5.0
    contact.oMc.rotation[:] = 0.0
    placement.wMo.translation[:] = 5.0
    np.testing.assert_array_equal(contact.fMc.homogeneous, before)
    assert placement.wMo.translation[0] != 5.0
    assert contact.oMc.rotation[2, 2] != 0.0


def test_unit_tangent_frames_follow_the_axis_rule(rng):
    """z the normal, x from the first world axis least aligned with it (ties included),
    right-handed and orthonormal: each frame built here with np.cross, one by one."""
    normals = rng.normal(size=(200, 3))
    ties = np.array(
        [[1, 0, 0], [0, -1, 0], [0, 0, 1], [1, 1, 0], [0, 1, -1], [1, 0, 1], [1, 1, 1], [-1, 1, 1]]
    )
    normals = np.vstack([normals, ties])
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    frames = unit_tangent_frames(normals)
    for z, R in zip(normals, frames):
        axis = np.eye(3)[int(np.argmin(np.abs(z)))]
        x = axis - (axis @ z) * z
        x /= np.linalg.norm(x)
        np.testing.assert_allclose(R, np.column_stack([x, np.cross(z, x), z]), atol=1e-15)
    np.testing.assert_allclose(frames, tangent_frames(normals), atol=1e-15)


def exact_circumcentre(points: np.ndarray) -> np.ndarray:
    """The centre of the sphere through four points, in exact rational arithmetic:
    ``2 (p_i - p_0) . c = |p_i|^2 - |p_0|^2`` (i = 1, 2, 3) by Cramer's rule."""
    p = [[Fraction(x) for x in row] for row in points]
    A = [[2 * (p[i][j] - p[0][j]) for j in range(3)] for i in (1, 2, 3)]
    b = [sum(x * x for x in p[i]) - sum(x * x for x in p[0]) for i in (1, 2, 3)]

    def det(M):
        return sum(
            M[0][j]
            * (M[1][(j + 1) % 3] * M[2][(j + 2) % 3] - M[1][(j + 2) % 3] * M[2][(j + 1) % 3])
            for j in range(3)
        )

    columns = [
        [[b[i] if j == k else A[i][j] for j in range(3)] for i in range(3)] for k in range(3)
    ]
    return np.array([float(det(M) / det(A)) for M in columns])


def test_four_point_sphere_and_the_planarity_test_agree_with_exact_arithmetic_and_the_svd(rng):
    """The sphere through four points is the exact one to rounding (relative to its radius
    and the conditioning of the points); the spread test on nearly flat points decides as
    the singular values say, whichever path (closed form or SVD) runs."""
    fast = slow = 0
    for flatness in 10.0 ** rng.uniform(-9, 0, size=300):
        points = rng.normal(size=(4, 3)) * [1.0, 1.0, flatness] @ pin.utils.rotate("x", 0.3)
        points = 0.05 * points + rng.normal(size=3)
        spread = np.linalg.svd(points - points.mean(axis=0), compute_uv=False)
        through = fitting.sphere_through_four(points)
        if spread[2] <= fitting.PLANARITY_TOLERANCE * spread[0]:
            assert through is None
            with pytest.raises(InvalidValueError, match="plane"):
                robots.fit_sphere(points)
            continue
        exact = exact_circumcentre(points)
        centre, radius, rms = robots.fit_sphere(points)
        exact_radius = np.linalg.norm(points[0] - exact)
        scale = 1e-14 * exact_radius * np.linalg.cond(points[1:] - points[0])
        np.testing.assert_allclose(centre, exact, rtol=0, atol=scale)
        assert radius == pytest.approx(exact_radius, rel=0, abs=scale)
        if through is None:
            slow += 1
            assert rms < scale
        else:
            fast += 1
            np.testing.assert_array_equal(through[0], centre)
            assert rms == 0.0
    assert fast > 100 and slow > 10  # both paths ran


def test_fit_object_sphere_follows_the_placement_rule(assemblies, rng):
    """fit_object_sphere gives place_object's sphere from the same fingertip centres,
    and checks the object it fits (not the sphere through the centres) against the
    size and fit limits, as place_object does."""
    assembly = assemblies["allegro"]
    tips = assembly.fingertips
    for _ in range(20):
        q = perturbed(assembly, rng, 0.03)
        placement = robots.place_object(assembly, q)
        centres = np.array([M.translation for M in fingertip_poses(assembly, q, tips)])
        centre, radius, rms = robots.fit_object_sphere(centres, tips[0].radius)
        np.testing.assert_array_equal(centre, placement.wMo.translation)
        assert radius == placement.shape.radius
        assert rms == placement.fit_rms
    # Centres about 50 mm from the centre, 2 mm in or out, tips of 45 mm: an object of
    # about 5 mm radius whose surface the tips miss by more than 10 % of its radius (but
    # by less than 10 % of the radius of the sphere through the centres).
    directions = rng.normal(size=(6, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    offsets = np.resize([0.002, -0.002], 6)[:, None] * directions
    points = 0.05 * directions + offsets
    _, rho, rms = robots.fit_sphere(points)
    assert 0.1 * (rho - 0.045) < rms < 0.1 * rho
    with pytest.raises(InvalidValueError, match="rms") as error:
        robots.fit_object_sphere(points, 0.045)
    assert error.value.name == "fingertip distance from the object surface (rms) [m]"
