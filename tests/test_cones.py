"""Friction cones: exact margins, polyhedral approximations, face/span agreement."""

import itertools

import clarabel
import numpy as np
import pinocchio as pin
import pytest
from scipy import sparse
from scipy.optimize import nnls

import statics
from statics import ContactModel, polyhedral_cone

MU, GAMMA = 0.6, 0.03


def sample_exact_cone(rng: np.random.Generator, model: ContactModel, n: int) -> np.ndarray:
    """Random forces in the exact cone, many near its boundary."""
    f_z = rng.uniform(0.1, 5.0, n)
    t = rng.uniform(0, 2 * np.pi, n)
    on_boundary = rng.random(n) < 0.3
    r = MU * f_z * np.where(on_boundary, 1.0, np.sqrt(rng.uniform(0, 1, n)))
    f = np.stack([r * np.cos(t), r * np.sin(t), f_z], axis=1)
    if model is ContactModel.SOFT_FINGER:
        m_z = GAMMA * f_z * np.where(on_boundary, rng.choice([-1.0, 1.0], n), rng.uniform(-1, 1, n))
        f = np.hstack([f, m_z[:, None]])
    if model is ContactModel.SOFT_FINGER_ELLIPTIC:
        u = rng.normal(size=(n, 3))  # a direction in (f_x / mu, f_y / mu, m_z / gamma)
        u *= (f_z * np.where(on_boundary, 1.0, rng.uniform(0, 1, n)) / np.linalg.norm(u, axis=1))[
            :, None
        ]
        f = np.column_stack([MU * u[:, 0], MU * u[:, 1], f_z, GAMMA * u[:, 2]])
    return f


FRICTION_MODELS = [ContactModel.POINT, ContactModel.SOFT_FINGER, ContactModel.SOFT_FINGER_ELLIPTIC]


@pytest.mark.parametrize("model", FRICTION_MODELS)
@pytest.mark.parametrize("edges", [3, 4, 8, 17])
def test_inner_inside_exact_inside_outer(model, edges, rng):
    inner = polyhedral_cone(model, MU, GAMMA, edges, "inner")
    outer = polyhedral_cone(model, MU, GAMMA, edges, "outer")
    alpha = rng.exponential(size=(inner.span.shape[1], 500)) * (rng.random((1, 500)) < 0.5)
    alpha[rng.integers(0, alpha.shape[0], 500), np.arange(500)] += 1.0
    f_inner = (inner.span @ alpha).T
    assert np.all(statics.in_cone(f_inner, model, MU, GAMMA, tol=1e-12))
    f_exact = sample_exact_cone(rng, model, 500)
    assert np.all(f_exact @ outer.faces.T <= 1e-12)
    # Margins are ordered the same way: inner <= exact <= outer.
    exact_margin = statics.cone_margin(f_exact, model, MU, GAMMA)
    assert np.all(inner.margin(f_exact) <= exact_margin + 1e-12)
    assert np.all(exact_margin <= outer.margin(f_exact) + 1e-12)


@pytest.mark.parametrize("model", [m for m in ContactModel if m.has_cone])
@pytest.mark.parametrize("approximation", ["inner", "outer"])
def test_face_and_span_forms_describe_the_same_cone(model, approximation, rng):
    cone = polyhedral_cone(model, MU, GAMMA, 6, approximation)
    F, H = cone.span, cone.faces
    np.testing.assert_allclose(H[:, model.normal_index], -1.0)
    assert np.all(H @ F <= 1e-12)  # every generator satisfies every face
    # Every face is tight on at least d - 1 generators (it is a facet of the span).
    tight = np.sum(np.abs(H @ F) < 1e-12, axis=1)
    assert np.all(tight >= model.dim - 1)
    # Random forces: H f <= 0 exactly when f is a non-negative combination of F (NNLS).
    scale = np.array([1.5 * MU, 1.5 * MU, 1.0, 1.5 * GAMMA])[: model.dim]
    if model is ContactModel.FRICTIONLESS:
        scale = np.ones(1)
    fs = rng.uniform(-1, 1, (400, model.dim)) * scale
    fs[:, model.normal_index] = np.abs(fs[:, model.normal_index]) + 0.05
    for f in fs:
        in_faces = np.max(H @ f) <= 0.0
        _, residual = nnls(F, f)
        margin = -np.max(H @ f)
        if abs(margin) > 1e-6:  # skip points on the boundary
            assert in_faces == (residual < 1e-9)


@pytest.mark.parametrize("edges", [3, 4, 8, 32])
def test_inner_apothem_is_mu_cos_pi_over_n(edges):
    inner = polyhedral_cone("point", MU, 0.0, edges, "inner")
    outer = polyhedral_cone("point", MU, 0.0, edges, "outer")
    half = np.pi / edges
    assert inner.apothem == pytest.approx(MU * np.cos(half), rel=1e-14)
    assert inner.friction_radius([np.cos(half), np.sin(half)]) == pytest.approx(
        MU * np.cos(half), rel=1e-12
    )
    assert inner.friction_radius([1.0, 0.0]) == pytest.approx(MU, rel=1e-12)
    assert outer.apothem == pytest.approx(MU, rel=1e-14)
    assert outer.friction_radius([1.0, 0.0]) == pytest.approx(MU / np.cos(half), rel=1e-12)
    # The force at the middle of an inner face is on the polyhedral boundary: margin 0.
    f_mid = np.array([MU * np.cos(half) ** 2, MU * np.cos(half) * np.sin(half), 1.0])
    assert inner.margin(f_mid) == pytest.approx(0.0, abs=1e-12)
    # Relative error of the inner disc is 1 - cos(pi/n): measured over many directions.
    t = np.linspace(0, 2 * np.pi, 2001)
    radii = [inner.friction_radius([np.cos(a), np.sin(a)]) for a in t]
    assert min(radii) == pytest.approx(MU * np.cos(half), rel=1e-6)
    assert max(radii) == pytest.approx(MU, rel=1e-12)


def test_polyhedral_cones_converge_to_exact():
    f = np.array([0.3, -0.2, 1.0, 0.01])
    exact = statics.cone_margin(f, "soft", MU, GAMMA)
    gaps = [
        polyhedral_cone("soft", MU, GAMMA, n, "outer").margin(f)
        - polyhedral_cone("soft", MU, GAMMA, n, "inner").margin(f)
        for n in (4, 8, 16, 32, 64)  # 64: statics.limits.MAX_EDGES
    ]
    assert all(a > b for a, b in itertools.pairwise(gaps))
    load = np.hypot(*f[:2]) / MU  # the friction load binds (|m_z| / gamma = 0.5 < 0.72)
    rho = np.cos(np.pi / 64)
    assert gaps[-1] <= (1.0 / rho - rho) * load + 1e-12
    assert polyhedral_cone("soft", MU, GAMMA, 64).margin(f) == pytest.approx(exact, abs=1e-3)


def test_soft_finger_product_cone_edges():
    cone = polyhedral_cone("soft", MU, GAMMA, 8)
    assert cone.span.shape == (4, 16)
    np.testing.assert_allclose(np.abs(cone.span[3]), GAMMA)
    np.testing.assert_allclose(np.hypot(cone.span[0], cone.span[1]), MU)
    # The corner (full friction, full torsion) is inside: the cone is a product.
    f = np.array([MU, 0.0, 1.0, GAMMA])
    assert statics.cone_margin(f, "soft", MU, GAMMA) == pytest.approx(0.0, abs=1e-15)
    assert cone.margin(f) == pytest.approx(0.0, abs=1e-12)


def test_exact_margin_and_utilisation_values():
    assert statics.cone_margin([0.3, 0.4, 2.0], "point", 0.5) == pytest.approx(1.0)
    assert statics.cone_margin([0.0, 0.0, 2.0, -0.05], "soft", 0.5, 0.1) == pytest.approx(1.5)
    assert statics.cone_margin([3.0], "frictionless", 0.0) == 3.0
    assert statics.friction_utilisation([0.3, 0.4, 2.0], "point", 0.5) == pytest.approx(0.5)
    assert statics.friction_utilisation([0, 0, 1.0, 0.08], "soft", 0.5, 0.1) == pytest.approx(0.8)
    assert statics.friction_utilisation([0.1, 0, 0.0], "point", 0.5) == np.inf
    assert statics.friction_utilisation([1e-12, 0, 1e-13], "point", 0.5) == 0.0
    assert statics.friction_utilisation([0.0, 0, 0.0], "point", 0.5) == 0.0
    assert not statics.in_cone([0.6, 0.0, 1.0], "point", 0.5)
    assert statics.in_cone([0.5, 0.0, 1.0], "point", 0.5)
    batch = statics.cone_margin(np.ones((4, 2, 3)), "point", 1.0)
    assert batch.shape == (4, 2)


def test_bad_cone_input():
    with pytest.raises(statics.InvalidValueError, match="edges"):
        polyhedral_cone("point", 0.5, edges=2)
    with pytest.raises(statics.InvalidValueError, match="edges"):
        polyhedral_cone("point", 0.5, edges=4.0)
    with pytest.raises(statics.UnknownNameError, match="inner"):
        polyhedral_cone("point", 0.5, approximation="inside")
    with pytest.raises(statics.InvalidValueError, match="mu"):
        polyhedral_cone("point", -1.0)
    with pytest.raises(statics.ShapeError):
        statics.cone_margin([1.0, 2.0], "point", 0.5)
    with pytest.raises(ValueError):
        polyhedral_cone("point", 0.5).span[0, 0] = 2.0


def elliptic_load(f, mu, gamma):
    """``sqrt(f_x^2 / mu^2 + f_y^2 / mu^2 + m_z^2 / gamma^2)``, component by component."""
    return np.sqrt((f[..., 0] / mu) ** 2 + (f[..., 1] / mu) ** 2 + (f[..., 3] / gamma) ** 2)


def test_elliptic_membership_margin_and_use_match_the_formula(rng):
    f = rng.normal(size=(2000, 4)) * np.array([MU, MU, 1.0, GAMMA])
    f[:, 2] = np.abs(f[:, 2]) + 0.01
    load = elliptic_load(f, MU, GAMMA)
    inside = (f[:, 0] ** 2 + f[:, 1] ** 2) / MU**2 + f[:, 3] ** 2 / GAMMA**2 <= f[:, 2] ** 2
    assert 200 < inside.sum() < 1800  # both sides sampled
    np.testing.assert_array_equal(statics.in_cone(f, "soft_elliptic", MU, GAMMA, tol=0.0), inside)
    np.testing.assert_allclose(
        statics.cone_margin(f, "soft_elliptic", MU, GAMMA), f[:, 2] - load, atol=1e-14
    )
    np.testing.assert_allclose(
        statics.friction_utilisation(f, "soft_elliptic", MU, GAMMA), load / f[:, 2], rtol=1e-14
    )
    # Full friction and full torsion at once: inside the product cone, 141 % in the elliptic one.
    corner = np.array([MU, 0.0, 1.0, GAMMA])
    assert statics.friction_utilisation(corner, "soft", MU, GAMMA) == pytest.approx(1.0)
    assert statics.friction_utilisation(corner, "soft_elliptic", MU, GAMMA) == pytest.approx(
        np.sqrt(2.0)
    )
    with pytest.raises(statics.InvalidValueError, match="gamma"):
        statics.Contact(pin.SE3.Identity(), model="soft_elliptic", mu=MU, gamma=0.0)


@pytest.mark.parametrize("edges", [3, 4, 6, 8, 12, 17])
def test_elliptic_error_bound_holds_and_is_attained(edges, rng):
    inner = polyhedral_cone("soft_elliptic", MU, GAMMA, edges, "inner")
    outer = polyhedral_cone("soft_elliptic", MU, GAMMA, edges, "outer")
    rho = inner.radius_ratio
    assert outer.radius_ratio == rho
    assert 0.4 < rho < 1.0
    # At f_z = 1: load <= load_inner <= load / rho and rho load <= load_outer <= load.
    f = sample_exact_cone(rng, ContactModel.SOFT_FINGER_ELLIPTIC, 5000)
    f[:, 2] = 1.0
    load = elliptic_load(f, MU, GAMMA)
    load_inner, load_outer = 1.0 - inner.margin(f), 1.0 - outer.margin(f)
    assert np.all(load <= load_inner + 1e-12)
    assert np.all(load_inner <= load / rho + 1e-12)
    assert np.all(rho * load <= load_outer + 1e-12)
    assert np.all(load_outer <= load + 1e-12)
    # The bound is tight: along the normal of the hull's nearest facet both ratios equal rho.
    _, facets, _ = statics.model.cones.unit_ball_polytopes(edges)
    nearest = facets[np.argmax(np.linalg.norm(facets, axis=1))]  # |c_k| = 1 / b_k
    u = nearest / np.linalg.norm(nearest)
    f_worst = np.array([MU * u[0], MU * u[1], 1.0, GAMMA * u[2]])
    assert elliptic_load(f_worst, MU, GAMMA) == pytest.approx(1.0)
    assert 1.0 - inner.margin(f_worst) == pytest.approx(1.0 / rho, rel=1e-12)
    assert 1.0 - outer.margin(f_worst) == pytest.approx(rho, rel=1e-12)
    # The m_z = 0 section is the n-gon of the point cone.
    section = np.column_stack([rng.normal(size=(200, 2)), np.ones(200), np.zeros(200)])
    point = polyhedral_cone("point", MU, 0.0, edges, "inner")
    np.testing.assert_allclose(inner.margin(section), point.margin(section[:, :3]), atol=1e-12)


def test_elliptic_ratio_converges_to_one():
    ratios = [polyhedral_cone("soft_elliptic", MU, GAMMA, n).radius_ratio for n in (4, 8, 16, 32)]
    assert all(a < b for a, b in itertools.pairwise(ratios))
    assert ratios[-1] > 0.99
    # The disc models' ratio is the apothem ratio cos(pi / n).
    assert polyhedral_cone("soft", MU, GAMMA, 8).radius_ratio == pytest.approx(np.cos(np.pi / 8))


def socp_min_norm(grasp, w_ext):
    """Min ``||f||^2`` with ``G f = -w_ext`` in exact elliptic cones, by Clarabel (an SOCP).

    Each contact's cone is ``(f_z, f_x / mu, f_y / mu, m_z / gamma)`` in the
    second-order cone: written as ``s = b - A f`` in ``SecondOrderConeT(4)``.
    """
    m = grasp.dim
    A_cones, cones = [], [clarabel.ZeroConeT(6)]
    for s, c in zip(grasp.slices, grasp.contacts):
        rows = np.zeros((4, m))
        rows[0, s.start + 2] = -1.0
        rows[1, s.start + 0] = -1.0 / c.mu
        rows[2, s.start + 1] = -1.0 / c.mu
        rows[3, s.start + 3] = -1.0 / c.gamma
        A_cones.append(rows)
        cones.append(clarabel.SecondOrderConeT(4))
    A = sparse.csc_matrix(np.vstack([grasp.grasp_map(), *A_cones]))
    b = np.concatenate([-w_ext, np.zeros(4 * len(grasp.contacts))])
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = 1e-9
    P = sparse.csc_matrix(np.eye(m))
    solution = clarabel.DefaultSolver(P, np.zeros(m), A, b, cones, settings).solve()
    assert str(solution.status) == "Solved", solution.status
    return np.array(solution.x)


@pytest.mark.parametrize("seed", range(4))
def test_exact_elliptic_min_norm_lies_between_the_polyhedral_optima(seed):
    rng = np.random.default_rng(seed)
    tetrahedron = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]]) / np.sqrt(3)
    points = 0.04 * tetrahedron @ pin.exp3(rng.normal(size=3)).T  # a force-closure grasp
    normals = -points + 0.01 * rng.normal(size=(4, 3))
    grasp = statics.Grasp.from_points_normals(points, normals, "soft_elliptic", MU, GAMMA)
    w_ext = np.r_[rng.normal(size=3), 0.02 * rng.normal(size=3)]
    f_exact = socp_min_norm(grasp, w_ext)
    np.testing.assert_allclose(grasp.grasp_map() @ f_exact, -w_ext, atol=1e-8)
    margins = [statics.cone_margin(f, "soft_elliptic", MU, GAMMA) for f in grasp.split(f_exact)]
    assert min(margins) > -1e-8
    norms = {}
    for approximation in ("inner", "outer"):
        forces = statics.contact_forces(grasp, w_ext, cone=approximation, edges=8)
        assert forces
        norms[approximation] = np.linalg.norm(forces.forces)
    exact = np.linalg.norm(f_exact)
    # Outer cones are larger (smaller optimum), inner ones smaller; at least one gap is real.
    assert norms["outer"] <= exact + 1e-6 <= norms["inner"] + 2e-6
    assert norms["inner"] - norms["outer"] > 1e-4
    # Finer cones close the gap.
    fine = statics.contact_forces(grasp, w_ext, cone="inner", edges=32)
    assert abs(np.linalg.norm(fine.forces) - exact) < norms["inner"] - exact + 1e-9
