"""Grasp quality: Ferrari-Canny epsilon (L1, Linf), volume, singular values, task scale, batch."""

import json
import math

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial import ConvexHull, QhullError

import statics
from statics import Contact, Grasp
from statics.analysis import quality as q
from statics.analysis.closure import force_closure
from statics.analysis.quality import (
    MinkowskiSum,
    PointSet,
    QualityStatus,
    SearchStatus,
    TaskStatus,
    WrenchNorm,
    batch_grasp_maps,
    characteristic_length,
    evaluate_grasps,
    ferrari_canny,
    inradius_search,
    isotropy,
    l1_epsilons,
    separated,
    sigma_min,
    simplex_directions,
    task_wrench_scale,
    wrench_space_volume,
)
from statics.analysis.quality import search as search_module
from statics.analysis.quality.metrics import scale_torques
from statics.model.grasp import box_grasp


def cube_grasp(a: float = 1.0, b: float = 0.5) -> Grasp:
    """12 frictionless contacts on the cube [-a, a]^3, two per face, offset by +-b.

    x faces are offset along y, y faces along z, z faces along x. A contact at
    (a, +-b, 0) pushing -x has wrench (-e_x, +-b e_z), so the 12 scaled wrenches are
    (+-e_i, +-c e_s(i)) with c = b / L, s = (x -> z, y -> x, z -> y): the union of
    three rectangles [-1, 1] x [-c, c] in orthogonal planes. The hull of such a
    union (a free sum) has the product of the polars as polar, so its inradius is
    1 / sqrt(3 R^2) with R = 1 / min(1, c) the circumradius of one rectangle's
    polar: epsilon = c / sqrt(3) for c < 1. Its volume is 2! 2! 2! / 6! (4 c)^3.
    """
    points, normals = [], []
    for s in (1, -1):
        for t in (1, -1):
            points += [[s * a, t * b, 0], [0, s * a, t * b], [t * b, 0, s * a]]
            normals += [[-s, 0, 0], [0, -s, 0], [0, 0, -s]]
    return Grasp.from_points_normals(points, normals, "frictionless")


def random_contacts(rng, n: int, k: int, noise: float, radius: float = 0.05):
    """Points on a sphere (n, k, 3) and inward normals tilted by ``noise``."""
    p = rng.normal(size=(n, k, 3))
    p *= radius / np.linalg.norm(p, axis=2, keepdims=True)
    normals = -p / radius + noise * rng.normal(size=(n, k, 3))
    return p, normals


def explicit_linf_epsilon(grasp: Grasp, edges: int, length: float) -> float:
    """Signed distance from the origin to the boundary of the explicit Minkowski sum of
    each contact's unit edges and the origin."""
    W = grasp.primitive_wrenches(edges).copy()
    W[3:] /= length
    sums = np.zeros((1, 6))
    start = 0
    for cone in grasp.cones(edges):
        block = np.vstack([W[:, start : start + cone.span.shape[1]].T, np.zeros(6)])
        sums = (sums[:, None, :] + block[None, :, :]).reshape(-1, 6)
        start += cone.span.shape[1]
    if np.linalg.matrix_rank(sums - sums[0]) < 6:
        return 0.0  # a flat set has no interior
    return float(-ConvexHull(sums).equations[:, -1].max())


# --- values known by hand ----------------------------------------------------------


def test_cube_epsilon_and_volume_by_hand():
    grasp = cube_grasp()
    L = math.hypot(1.0, 0.5)
    c = 0.5 / L
    result = ferrari_canny(grasp)
    assert result.status is QualityStatus.OK and result.length == pytest.approx(L)
    assert result.value == pytest.approx(c / math.sqrt(3), abs=1e-9)
    assert result.norm is WrenchNorm.L1 and result.rank == 6 and result.facets == 64
    user = ferrari_canny(grasp, length=2.0)
    assert user.length == 2.0 and user.value == pytest.approx(0.25 / math.sqrt(3), abs=1e-9)
    volume = wrench_space_volume(grasp)
    assert volume.status is QualityStatus.OK
    assert volume.value == pytest.approx(8 / math.factorial(6) * (4 * c) ** 3, abs=1e-9)
    # Linf: at most 1 N at each contact, so the L1 set is inside the Linf set.
    linf = ferrari_canny(grasp, "Linf")
    assert linf.status is QualityStatus.OK and result.value - 1e-12 <= linf.value


def test_singular_values_of_the_seed_grasp_map_by_hand():
    """The box grasp: the rows of G are orthogonal, so the singular values are row norms.

    r = 1: every row has norm sqrt(2). r = 2, SI units: the rows tau_x and tau_z carry
    r, norm sqrt(8). r = 2 with L = 2: those rows are back to sqrt(2) but the torsion
    row tau_y (entries +-1, not lever arms) drops to sqrt(2) / 2.
    """
    assert sigma_min(box_grasp()) == pytest.approx(math.sqrt(2), abs=1e-12)
    assert isotropy(box_grasp()) == pytest.approx(1.0, abs=1e-12)
    wide = box_grasp(r=2.0)
    assert sigma_min(wide, length=1.0) == pytest.approx(math.sqrt(2), abs=1e-12)
    assert isotropy(wide, length=1.0) == pytest.approx(0.5, abs=1e-12)
    assert sigma_min(wide) == pytest.approx(math.sqrt(0.5), abs=1e-12)
    assert isotropy(wide) == pytest.approx(0.5, abs=1e-12)
    antipodal = Grasp.from_points_normals([[0, -1, 0], [0, 1, 0]], [[0, 1, 0], [0, -1, 0]])
    assert sigma_min(antipodal) == pytest.approx(0.0, abs=1e-12)
    single = Grasp([box_grasp().contacts[0]])  # 4 columns: sigma_5 = sigma_6 = 0
    assert sigma_min(single) == 0.0 and isotropy(single) == 0.0


def test_task_wrench_scale_of_the_seed_grasp_by_hand():
    """Fingers squeezing along y, 1 N each: friction lifts 2 mu = 1 N along z; torsion
    resists 2 gamma = 0.2 N m about y (lever arms along y give no torque about y)."""
    grasp = box_grasp(mu=0.5, gamma=0.1)
    load, twist = [0, 0, -1, 0, 0, 0], [0, 0, 0, 0, -1, 0]
    result = task_wrench_scale(grasp, [load, twist])
    np.testing.assert_allclose(result.scales, [1.0, 0.2], atol=1e-9)
    assert result.scale == pytest.approx(0.2, abs=1e-9) and result.worst == 1
    assert result.status is TaskStatus.RESISTED
    G = grasp.grasp_map()
    for f, s, w in zip(result.forces, result.scales, [load, twist]):
        np.testing.assert_allclose(G @ f, -s * np.array(w), atol=1e-9)
        assert np.all(f[[2, 6]] <= 1.0 + 1e-9)
    doubled = task_wrench_scale(grasp, load, f_max=[2.0, 2.0])
    assert doubled.scale == pytest.approx(2.0, abs=1e-9)
    antipodal = Grasp.from_points_normals([[0, -1, 0], [0, 1, 0]], [[0, 1, 0], [0, -1, 0]])
    about_the_line = task_wrench_scale(antipodal, [0, 0, 0, 0, 1, 0])
    assert about_the_line.scale == pytest.approx(0.0, abs=1e-9)
    assert about_the_line.status is TaskStatus.NOT_RESISTED


# --- invariance and scaling -----------------------------------------------------------


def force_closure_grasps(rng, n: int, k: int, model: str = "soft", mu: float = 0.6):
    grasps = []
    while len(grasps) < n:
        p, normals = random_contacts(rng, 1, k, 0.3)
        grasp = Grasp.from_points_normals(p[0], normals[0], model, mu, 0.01)
        if force_closure(grasp):
            grasps.append(grasp)
    return grasps


def test_epsilon_is_invariant_under_rotating_the_grasp(rng):
    for i, grasp in enumerate(force_closure_grasps(rng, 12, 4)):
        rotated = grasp.expressed_in(pin.SE3(pin.exp3(rng.normal(size=3)), np.zeros(3)))
        for norm in ("L1", "Linf") if i < 4 else ("L1",):
            a, b = ferrari_canny(grasp, norm), ferrari_canny(rotated, norm)
            assert a.status is b.status
            assert a.value == pytest.approx(b.value, abs=1e-9)
            assert a.length == pytest.approx(b.length, abs=1e-12)


def test_epsilon_scaling_with_the_characteristic_length(rng):
    """W_L = diag(I, I / L) W. Scaling points and gamma by s scales torques by s, so
    with L -> s L the scaled wrenches, hence epsilon and volume, are unchanged. For
    L -> infinity the torque coordinates vanish: epsilon <= max_j |tau_j| / L."""
    for grasp in force_closure_grasps(rng, 6, 3):
        s = 3.0
        scaled = Grasp(
            [
                Contact.from_point_normal(s * c.point, c.normal, "soft", c.mu, s * c.gamma)
                for c in grasp.contacts
            ]
        )
        a, b = ferrari_canny(grasp), ferrari_canny(scaled)
        assert b.length == pytest.approx(s * a.length, rel=1e-12)
        assert b.value == pytest.approx(a.value, abs=1e-9)
        assert ferrari_canny(scaled, length=0.2).value == pytest.approx(
            ferrari_canny(grasp, length=0.2 / s).value, abs=1e-9
        )
        v_a, v_b = wrench_space_volume(grasp).value, wrench_space_volume(scaled).value
        assert v_b == pytest.approx(v_a, rel=1e-9)
        long = 100.0 * a.length
        torques = np.abs(grasp.primitive_wrenches()[3:]).max()
        assert 0.0 < ferrari_canny(grasp, length=long).value <= torques / long + 1e-12


def test_epsilon_grows_with_mu(rng):
    """Inner n-gons of the same orientation: a larger mu contains the smaller one's."""
    gains = []
    for grasp in force_closure_grasps(rng, 10, 4, "point", mu=0.3):
        points = [c.point for c in grasp.contacts]
        normals = [c.normal for c in grasp.contacts]
        values = [
            ferrari_canny(Grasp.from_points_normals(points, normals, "point", mu)).value
            for mu in (0.3, 0.45, 0.6, 0.8, 1.0)
        ]
        assert np.all(np.diff(values) >= -1e-12)
        gains.append(values[-1] - values[0])
    assert min(gains) > 0.0


def test_epsilon_is_zero_exactly_when_not_in_force_closure(rng):
    """1,000 random grasps with 3-4 point contacts and 4-8 edges; both verdicts occur."""
    closures = 0
    for i in range(1000):
        k, edges = 3 + i % 2, 4 + i % 5
        p, normals = random_contacts(rng, 1, k, noise=0.5)
        grasp = Grasp.from_points_normals(p[0], normals[0], "point", rng.uniform(0.2, 0.8))
        result, closure = ferrari_canny(grasp, edges=edges), force_closure(grasp, edges)
        assert (result.value > 0.0) == bool(closure), i
        assert (result.status is QualityStatus.OK) == bool(closure)
        if not closure:
            assert result.value == 0.0
        closures += bool(closure)
    assert 150 < closures < 850


# --- Linf -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("model", "k", "edges"),
    [("point", 3, 4), ("point", 3, 5), ("point", 4, 3), ("point", 4, 4), ("soft", 3, 3),
     ("soft", 3, 4)],
)  # fmt: skip
def test_linf_equals_the_explicit_minkowski_sum(model, k, edges, rng):
    """Compared with the hull of all g^k sums (64 to 512 points)."""
    t = 2 * np.pi * np.arange(k) / k
    ring = np.stack([np.cos(t), np.sin(t), np.zeros(k)], axis=1) * 0.05
    positives = 0
    for trial in range(5):
        p = ring + 0.01 * trial * rng.normal(size=(k, 3))
        normals = -ring / 0.05 + 0.05 * trial * rng.normal(size=(k, 3))
        grasp = Grasp.from_points_normals(p, normals, model, 0.5, 0.01)
        result = ferrari_canny(grasp, "Linf", edges=edges)
        expected = explicit_linf_epsilon(grasp, edges, result.length)
        if expected > 1e-9:
            assert result.status is QualityStatus.OK
            assert result.value == pytest.approx(expected, abs=1e-9)
            positives += 1
        else:
            assert result.value == 0.0 and result.status is QualityStatus.ORIGIN_NOT_INTERIOR
    assert positives >= 2


#: Both L1 searches: on qhull's hulls, and compiled (where numba imports).
SEARCHES = [
    pytest.param(False, id="qhull"),
    pytest.param(
        True,
        id="compiled",
        marks=pytest.mark.skipif(not q.search_is_compiled(), reason="no numba"),
    ),
]


@pytest.mark.parametrize("compiled", SEARCHES)
def test_expanding_polytope_equals_the_full_hull(compiled, rng):
    """On random clouds, origin inside or not, and on real grasps, the search gives
    the full qhull hull's smallest facet offset."""
    statuses = set()
    clouds = [
        rng.normal(size=(int(rng.integers(10, 60)), 6)) + rng.normal(size=6) * rng.uniform(0, 1.5)
        for _ in range(40)
    ]
    grasps = [
        g.primitive_wrenches().T / [1, 1, 1, 0.05, 0.05, 0.05]
        for g in force_closure_grasps(rng, 10, 4)
    ]
    for points in clouds + grasps:
        result = next(l1_epsilons(points.T[None], 0, compiled))
        full = -ConvexHull(points).equations[:, -1].max()
        if full > 1e-9:
            assert result.status is QualityStatus.OK
            assert result.value == pytest.approx(full, abs=1e-12)
        else:
            assert result.status is QualityStatus.ORIGIN_NOT_INTERIOR and result.value == 0.0
        statuses.add(result.status)
    assert statuses == {QualityStatus.OK, QualityStatus.ORIGIN_NOT_INTERIOR}


def test_soft_grasp_epsilon_equals_the_full_hull(rng):
    """4 soft fingers, 8 edges (64 primitive wrenches), in force closure or not: the search,
    which stops early without force closure, gives the full hull's verdict and epsilon."""
    p, normals = random_contacts(rng, 30, 4, noise=0.35)
    verdicts = set()
    for points, n in zip(p, normals):
        grasp = Grasp.from_points_normals(points, n, "soft", 0.5, 0.005)
        result = ferrari_canny(grasp)
        W = grasp.primitive_wrenches().copy()
        W[3:] /= result.length
        full = -ConvexHull(W.T).equations[:, -1].max()
        if full > 1e-9:
            assert result.status is QualityStatus.OK
            assert result.value == pytest.approx(full, abs=1e-9)
        else:
            assert result.status is QualityStatus.ORIGIN_NOT_INTERIOR and result.value == 0.0
        verdicts.add(result.status)
    assert verdicts == {QualityStatus.OK, QualityStatus.ORIGIN_NOT_INTERIOR}


def test_search_falls_back_to_merging_when_the_incremental_hull_fails():
    """Four point contacts with 5-edge cones, in force closure: after support points are
    added to the hull without merging, one of them lies outside a facet; the search
    rebuilds with qhull's merging (``merged``) and still gives the explicit sum's epsilon,
    as ferrari_canny's Linf epsilon, which runs the same search."""
    points = [
        [0.012007555038637794, 0.03554444793293877, -0.03305163903858157],
        [-0.04152409071561958, 0.011055222085864982, -0.025564271060861465],
        [0.043425079717942384, -0.017932744177230574, 0.017107867715304342],
        [0.017011687578372108, -0.04641902338258473, -0.007475075514194698],
    ]
    normals = [
        [0.09996933337975217, -0.9662015134575324, 0.16977388978253594],
        [1.9030373829958638, -0.42974364872118775, 0.6034115982847522],
        [-0.48121081404411975, 0.3383977932950798, 0.14442255124751036],
        [-0.45282184893070654, 1.180546967340423, 0.02012801746014009],
    ]
    grasp = Grasp.from_points_normals(points, normals, "point", 0.5)
    L = characteristic_length(grasp)
    W = scale_torques(grasp.primitive_wrenches(5), L)  # 4 contacts x 5 edges, and the origin
    sum_of_cones = MinkowskiSum(np.concatenate([W.T.reshape(4, 5, 6), np.zeros((4, 1, 6))], 1))
    start = sum_of_cones.new_points(sum_of_cones.support(simplex_directions(6))[1])
    search = inradius_search(sum_of_cones, start)
    assert search.merged, "the incremental hull did not fail: the case no longer tests the fallback"
    expected = explicit_linf_epsilon(grasp, 5, L)
    assert search.status is SearchStatus.CONVERGED
    assert search.lower == pytest.approx(expected, abs=1e-12)
    result = ferrari_canny(grasp, "Linf", edges=5)
    assert result.status is QualityStatus.OK and result.length == L
    assert result.value == min(search.lower, search.upper) and result.facets == search.facets
    assert result.value == pytest.approx(expected, abs=1e-12)


def test_linf_bounds_and_closure(rng):
    """conv(union) is inside P_inf, and (1/k) P_inf inside conv(union):
    eps_1 <= eps_inf <= k eps_1; both are zero exactly without force closure. One
    finger against two needs unequal normal forces: still a positive Linf epsilon."""
    for grasp in force_closure_grasps(rng, 4, 3):
        e1, einf = ferrari_canny(grasp).value, ferrari_canny(grasp, "Linf").value
        assert e1 - 1e-12 <= einf <= 3 * e1 + 1e-12
    grasp = Grasp.from_points_normals(
        [[1, 0, 0], [-1, 0.5, 0], [-1, -0.5, 0]], [[-1, 0, 0], [1, 0, 0], [1, 0, 0]], "soft", 0.3,
        0.05,
    )  # fmt: skip
    assert force_closure(grasp) and ferrari_canny(grasp).value > 0.05
    assert ferrari_canny(grasp, "Linf").value >= ferrari_canny(grasp).value
    p, n = random_contacts(rng, 60, 3, 0.6)
    for points, normals in zip(p, n):
        g = Grasp.from_points_normals(points, normals, "point", 0.5)
        assert (ferrari_canny(g, "Linf").value > 0.0) == bool(force_closure(g))


# --- the generic search in R^d -------------------------------------------------------


class Box:
    """The oracle of the box ``centre + [-half, half]`` in R^d, written from its support
    function ``h(u) = u . centre + sum_i |u_i| half_i``; a vertex is known by its signs."""

    def __init__(self, half, centre=None):
        self.half = np.asarray(half, dtype=float)
        self.centre = np.zeros_like(self.half) if centre is None else np.asarray(centre, float)
        self.seen = set()

    def support(self, directions):
        signs = np.where(directions >= 0.0, 1, -1)
        return directions @ self.centre + np.abs(directions) @ self.half, signs

    def new_points(self, keys):
        fresh = [row for row in dict.fromkeys(map(tuple, keys.tolist())) if row not in self.seen]
        self.seen.update(fresh)
        return self.centre + np.array(fresh, dtype=float).reshape(-1, len(self.half)) * self.half


def started(oracle, d: int):
    """The search from the oracle's support points along the d + 1 simplex directions."""
    return inradius_search(oracle, oracle.new_points(oracle.support(simplex_directions(d))[1]))


@pytest.mark.parametrize(
    ("half", "centre", "inradius", "weakest"),
    [
        ([2.0, 0.5], None, 0.5, [0, 1]),
        ([3.0, 2.0, 0.5], None, 0.5, [0, 0, 1]),
        ([3.0, 2.0, 1.0], [0.5, -0.3, 0.1], 0.9, [0, 0, -1]),  # faces at 1.1 and -0.9
        ([1.5, 1.0, 2.0, 0.25], [0.0, 0.0, 0.0, 0.05], 0.2, [0, 0, 0, -1]),
    ],
)
def test_generic_search_finds_the_inradius_of_a_box(half, centre, inradius, weakest):
    """The inradius of a box about an interior point is its distance to the nearest face,
    whose outward normal is the weakest direction (up to its sign when centred)."""
    result = started(Box(half, centre), len(half))
    assert result.status is SearchStatus.CONVERGED
    assert result.lower - 1e-12 <= inradius <= result.upper + 1e-12
    assert result.upper - result.lower <= 1e-9
    assert result.lower == pytest.approx(inradius, abs=1e-9)
    direction = result.weakest if centre is not None else np.abs(result.weakest)
    np.testing.assert_allclose(direction, weakest, atol=1e-9)
    assert result.facets >= 2 * len(half) and not result.weakest.flags.writeable


def test_generic_search_on_a_cross_polytope_from_one_vertex():
    """``conv(+-a_i e_i)`` in R^3: every facet ``sum_i s_i x_i / a_i = 1`` has offset
    ``1 / |1 / a|``; the search starts from one vertex and completes it to R^3 itself."""
    a = np.array([1.0, 2.0, 4.0])
    octahedron = PointSet(np.vstack([np.diag(a), -np.diag(a)]))
    result = inradius_search(octahedron, octahedron.new_points(np.array([0])))
    inradius = 1.0 / np.linalg.norm(1.0 / a)
    assert result.status is SearchStatus.CONVERGED
    assert result.lower - 1e-12 <= inradius <= result.upper + 1e-12
    assert result.upper - result.lower <= 1e-9
    np.testing.assert_allclose(np.abs(result.weakest), inradius / a, atol=1e-9)
    assert result.points == 6 and result.facets == 8


def test_generic_search_outside_and_flat_sets():
    """The origin 2 from a box: the search stops once a facet normal u has ``h(u) <= 0``
    (NOT_INTERIOR), which separates; a flat square has no interior (FLAT)."""
    outside = Box([1.0, 1.0, 1.0], [3.0, 0.0, 0.0])
    result = started(outside, 3)
    assert result.status is SearchStatus.NOT_INTERIOR
    assert result.lower <= -2.0 <= result.upper <= q.EPSILON_TOLERANCE
    assert outside.support(result.weakest[None])[0][0] == pytest.approx(result.upper, abs=1e-12)
    square = Box([1.0, 1.0, 0.0])
    flat = started(square, 3)
    assert flat.status is SearchStatus.FLAT and flat.facets == 0
    assert flat.upper == pytest.approx(0.0, abs=1e-12) and flat.lower == -np.inf
    np.testing.assert_allclose(np.abs(flat.weakest), [0, 0, 1], atol=1e-12)
    with pytest.raises(statics.ShapeError, match="vertices"):
        inradius_search(square, np.zeros((3, 1)))


# --- degenerate inputs ------------------------------------------------------------


def test_degenerate_grasps_give_a_status_not_an_exception(rng):
    antipodal = Grasp.from_points_normals([[0, -1, 0], [0, 1, 0]], [[0, 1, 0], [0, -1, 0]])
    soft = box_grasp().contacts[0]
    repeated = Grasp([soft, soft, soft])
    at_origin = Grasp.from_points_normals(np.zeros((3, 3)), np.eye(3), "point")
    for grasp in (antipodal, repeated, at_origin):
        for norm in ("L1", "Linf"):
            result = ferrari_canny(grasp, norm)
            assert result.value == 0.0 and result.status is QualityStatus.RANK_DEFICIENT
        assert wrench_space_volume(grasp).status is QualityStatus.RANK_DEFICIENT
    assert ferrari_canny(at_origin).length == 1.0
    # Six frictionless contacts: rank 6, but six points always lie on a hyperplane.
    six = Grasp.from_points_normals(
        rng.normal(size=(6, 3)), rng.normal(size=(6, 3)), "frictionless"
    )
    assert ferrari_canny(six).status is QualityStatus.ORIGIN_NOT_INTERIOR
    assert wrench_space_volume(six).value == 0.0
    # Coplanar contacts (z = 0, in-plane normals) and a nearly antipodal pair.
    t = np.linspace(0, 2 * np.pi, 5)[:-1]
    ring = np.stack([np.cos(t), np.sin(t), np.zeros(4)], axis=1)
    coplanar = Grasp.from_points_normals(ring, -ring, "point", 0.5)
    assert (ferrari_canny(coplanar).value > 0) == bool(force_closure(coplanar))
    nearly = Grasp.from_points_normals([[0, -1, 1e-13], [0, 1, 0]], [[0, 1, 0], [0, -1, 0]])
    assert ferrari_canny(nearly).value == 0.0


def test_qhull_failures_become_a_status(monkeypatch, rng):
    def failing_hull(points, qhull_options=None, incremental=False):
        raise QhullError("QH6154 Qhull precision error: initial simplex is flat\nmore")

    grasp = force_closure_grasps(rng, 1, 3)[0]
    W = (
        grasp.primitive_wrenches()
        / np.r_[np.ones(3), np.full(3, q.characteristic_length(grasp))][:, None]
    )
    monkeypatch.setattr(search_module, "ConvexHull", failing_hull)
    result = next(l1_epsilons(W[None], 0, compiled=False))
    assert result.value == 0.0 and result.status is QualityStatus.QHULL_ERROR
    assert result.message == "QH6154 Qhull precision error: initial simplex is flat"
    for result in (ferrari_canny(grasp, "Linf"), wrench_space_volume(grasp)):
        assert result.value == 0.0 and result.status is QualityStatus.QHULL_ERROR
        assert result.message == "QH6154 Qhull precision error: initial simplex is flat"


# --- batch evaluation -----------------------------------------------------------------


@pytest.mark.parametrize("model", ["frictionless", "point", "soft", "soft_elliptic"])
def test_batch_grasp_maps_equal_grasp_map(model, rng):
    p, normals = random_contacts(rng, 30, 3, noise=1.0)
    G = batch_grasp_maps(p, normals, model)
    for i in range(30):
        expected = Grasp.from_points_normals(p[i], normals[i], model, 0.5, 0.01).grasp_map()
        np.testing.assert_allclose(G[i], expected, atol=1e-14)


@pytest.mark.parametrize(
    ("model", "length"), [("soft", None), ("point", 0.1), ("soft_elliptic", None)]
)
def test_batch_evaluation_equals_one_by_one(model, length, rng):
    p, normals = random_contacts(rng, 16, 4, noise=0.4)
    batch = evaluate_grasps(p, normals, mu=0.6, model=model, gamma=0.01, edges=6, length=length)
    assert 0 < batch.force_closure.sum() < 16
    for i in range(16):
        grasp = Grasp.from_points_normals(p[i], normals[i], model, 0.6, 0.01)
        closure = force_closure(grasp, 6)
        epsilon = ferrari_canny(grasp, edges=6, length=length)
        assert batch.force_closure[i] == bool(closure)
        assert batch.epsilon[i] == pytest.approx(epsilon.value, abs=1e-12)
        assert batch.epsilon_status[i] is epsilon.status
        assert batch.length[i] == pytest.approx(epsilon.length, abs=1e-15)
        assert batch.sigma_min[i] == pytest.approx(sigma_min(grasp, length), abs=1e-12)
        assert batch.isotropy[i] == pytest.approx(isotropy(grasp, length), abs=1e-12)


def test_batch_equals_the_full_hull_and_the_lp(rng):
    """200 grasps like the benchmark's (4 soft fingers, 8 edges, about half in force
    closure): the verdicts equal the LP's, the epsilons one qhull hull of all 64 wrenches;
    the Frank-Wolfe screen settles most grasps that are not in force closure."""
    p, normals = random_contacts(rng, 200, 4, noise=0.35)
    batch = evaluate_grasps(p, normals, mu=0.5, gamma=0.005, edges=8)
    assert 50 < batch.force_closure.sum() < 150
    for i in range(200):
        grasp = Grasp.from_points_normals(p[i], normals[i], "soft", 0.5, 0.005)
        assert batch.force_closure[i] == bool(force_closure(grasp, 8))
        W = grasp.primitive_wrenches(8).copy()
        W[3:] /= batch.length[i]
        full = -ConvexHull(W.T).equations[:, -1].max()
        if batch.force_closure[i]:
            assert batch.epsilon[i] == pytest.approx(full, abs=1e-12)
        else:
            assert batch.epsilon[i] == 0.0 and full <= q.EPSILON_TOLERANCE
    W_L = np.stack(
        [
            Grasp.from_points_normals(a, b, "soft", 0.5, 0.005).primitive_wrenches(8)
            / np.r_[np.ones(3), np.full(3, L)][:, None]
            for a, b, L in zip(p, normals, batch.length)
        ]
    )
    proven = separated(np.ascontiguousarray(W_L.transpose(0, 2, 1)), 100)
    assert not np.any(proven & batch.force_closure)
    assert proven.sum() > 0.7 * (~batch.force_closure).sum()


def test_separation_proofs_hold_on_the_boundary(rng):
    """Wrench sets with the origin on their boundary (one coordinate of every point >= 0,
    a face through the origin) or just inside or outside it: a set is called separated
    only when a direction u with h(u) <= EPSILON_TOLERANCE exists (full hull), never when
    the origin is strictly inside."""
    clouds, inside = [], []
    for trial in range(60):
        points = rng.normal(size=(int(rng.integers(12, 40)), 6))
        shift = [0.0, -1e-9, 1e-9, -0.05, 0.05][trial % 5]
        points[:, 0] = np.abs(points[:, 0]) + shift
        points[: 6 + trial % 3, 0] = shift  # a face of the set lies in w_0 = shift
        clouds.append(points)
        inside.append(-ConvexHull(points).equations[:, -1].max() > q.EPSILON_TOLERANCE)
    for points, strictly_inside in zip(clouds, inside):
        if separated(points[None], 200)[0]:
            assert not strictly_inside
    assert any(inside) and not all(inside)
    assert any(separated(points[None], 200)[0] for points in clouds)


def test_chunked_evaluation_equals_unchunked(rng):
    """Grasp maps, wrenches and singular values built in chunks of 1, 5 (with a remainder)
    or all 23 grasps at once give identical results."""
    p, normals = random_contacts(rng, 23, 4, noise=0.4)
    whole = evaluate_grasps(p, normals, mu=0.6, gamma=0.01, edges=6)
    assert 0 < whole.force_closure.sum() < 23
    for chunk in (1, 5, 23):
        part = evaluate_grasps(p, normals, mu=0.6, gamma=0.01, edges=6, chunk=chunk)
        for name in ("force_closure", "epsilon", "sigma_min", "isotropy", "length"):
            np.testing.assert_array_equal(getattr(part, name), getattr(whole, name), err_msg=name)
        assert part.epsilon_status == whole.epsilon_status


def test_batch_progress_bar_is_optional(capsys, rng):
    p, normals = random_contacts(rng, 3, 4, noise=0.3)
    evaluate_grasps(p, normals)
    assert capsys.readouterr().err == ""
    evaluate_grasps(p, normals, progress=True)
    assert capsys.readouterr().err.endswith("] 3/3\n")


# --- bad input --------------------------------------------------------------------


def test_bad_input_raises_typed_errors():
    grasp = box_grasp()
    with pytest.raises(statics.UnknownNameError, match="L1"):
        ferrari_canny(grasp, norm="L2")
    with pytest.raises(statics.InvalidValueError, match="length"):
        ferrari_canny(grasp, length=0.0)
    with pytest.raises(statics.InvalidValueError, match="Grasp"):
        ferrari_canny(grasp.contacts)
    with pytest.raises(statics.InvalidValueError, match="edges"):
        wrench_space_volume(grasp, edges=2)
    with pytest.raises(statics.InvalidValueError, match="non-zero"):
        task_wrench_scale(grasp, np.zeros(6))
    with pytest.raises(statics.InvalidValueError, match="f_max"):
        task_wrench_scale(grasp, [0, 0, 1, 0, 0, 0], f_max=-1.0)
    with pytest.raises(statics.ShapeError):
        task_wrench_scale(grasp, [0, 0, 1])
    with pytest.raises(statics.ShapeError):
        evaluate_grasps(np.zeros((2, 3, 3)), np.ones((2, 4, 3)))
    with pytest.raises(statics.InvalidValueError, match="gamma"):
        evaluate_grasps(np.zeros((2, 3, 3)), np.ones((2, 3, 3)), gamma=0.0)
    for chunk in (0, 2.5, True):
        with pytest.raises(statics.InvalidValueError, match="chunk"):
            evaluate_grasps(np.zeros((2, 3, 3)), np.ones((2, 3, 3)), chunk=chunk)


# --- command line ---------------------------------------------------------------------


def test_cli_evaluate_matches_the_api(tmp_path, capsys):
    from statics.analysis.quality import random_sphere_grasps
    from statics.cli.main import main

    points, normals = random_sphere_grasps(20, 4, seed=3)
    np.savez(tmp_path / "grasps.npz", points=points, normals=normals)
    out = tmp_path / "quality.json"
    assert main(["evaluate", "--grasps", str(tmp_path / "grasps.npz"), "--json", str(out)]) == 0
    text = capsys.readouterr()
    assert "force closure:" in text.out and "20/20" in text.err  # the progress bar
    data = json.loads(out.read_text())
    expected = evaluate_grasps(points, normals, 0.5, "soft", 0.002, 8)
    assert data["force_closure"] == expected.force_closure.tolist()
    np.testing.assert_allclose(data["epsilon_l1"], expected.epsilon, atol=1e-12)
    assert main(["evaluate", "--random", "5", "--no-progress"]) == 0
    assert "/5" not in capsys.readouterr().err
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    assert main(["evaluate", "--grasps", str(tmp_path / "bad.npz")]) == 2
    assert "'points' and 'normals'" in capsys.readouterr().err
