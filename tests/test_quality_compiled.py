"""The compiled L1 epsilon search (numba) against qhull's search and the full qhull hull."""

import subprocess
import sys

import numpy as np
import pytest
from scipy.spatial import ConvexHull

pytest.importorskip("numba")  # then compiled_epa must import: an error is a failure

from statics import Grasp
from statics.analysis import quality as q
from statics.analysis.quality import (
    EpsilonSearch,
    PointSet,
    QualityStatus,
    complete_vertices,
    l1_epsilons,
    random_sphere_grasps,
    simplex_directions,
)
from statics.analysis.quality import compiled as compiled_epa
from statics.model.grasp import box_grasp


def scaled_wrenches(points, normals, model, mu, gamma, edges) -> np.ndarray:
    """Primitive wrenches (n, 6, g) of grasps built one by one, torques divided by the
    largest contact distance."""
    sets = []
    for p, n in zip(points, normals):
        W = Grasp.from_points_normals(p, n, model, mu, gamma).primitive_wrenches(edges).copy()
        W[3:] /= np.linalg.norm(p, axis=1).max()
        sets.append(W)
    return np.stack(sets)


def both_searches(W: np.ndarray) -> tuple[list, list]:
    """``l1_epsilons`` of W (n, 6, g) on qhull's hulls and compiled, without the
    Frank-Wolfe screen (every grasp of rank 6 that is not flat is searched)."""
    return list(l1_epsilons(W, 0, compiled=False)), list(l1_epsilons(W, 0, compiled=True))


def full_hull_epsilon(points: np.ndarray) -> float:
    """The smallest facet offset of qhull's hull of all points (g, 6)."""
    return float(-ConvexHull(points).equations[:, -1].max())


def compiled_statuses(W: np.ndarray) -> np.ndarray:
    """Statuses of the compiled search run directly on each set of W (n, 6, g) from
    the support points along the simplex directions and, where those span less than R^6,
    the points that complete them."""
    codes = []
    for points in W.transpose(0, 2, 1):
        found = PointSet(points)
        complete_vertices(found, found.new_points(found.support(simplex_directions(6))[1]))
        start = np.flatnonzero(found.found)
        codes.append(
            compiled_epa.search(points.copy(), start, 4, q.EPSILON_TOLERANCE, q.HULL_TOLERANCE)[1]
        )
    return np.array(codes)


def test_the_compiled_search_runs_where_numba_imports():
    assert q.search_is_compiled()


def test_numba_is_imported_by_the_first_search_not_by_import_statics():
    """numba costs 0.3 s and 150 MB to import: only an L1 search brings it in."""
    script = (
        "import sys, statics; before = 'numba' in sys.modules; "
        "statics.evaluate_grasps(*statics.random_sphere_grasps(2, 4, seed=0), mu=0.5); "
        "print(before, 'numba' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "True"]


@pytest.mark.parametrize(
    ("model", "contacts", "edges", "gamma"),
    [("soft", 4, 8, 0.005), ("soft", 3, 6, 0.02), ("point", 4, 8, 0.0), ("point", 3, 4, 0.0)],
)
def test_compiled_search_equals_qhull_and_the_full_hull(model, contacts, edges, gamma):
    """Random grasps (about half in force closure): the same statuses and epsilons as the
    search on qhull's hulls (1e-12 relative) and as the full hull of all wrenches; the
    compiled search decides every grasp that reaches it, none falls back."""
    points, normals = random_sphere_grasps(150, contacts, seed=5)
    W = scaled_wrenches(points, normals, model, 0.5, gamma, edges)
    reference, compiled = both_searches(W)
    assert [r.status for r in compiled] == [r.status for r in reference]
    for result, expected, w in zip(compiled, reference, W):
        assert result.value == pytest.approx(expected.value, rel=1e-12, abs=0.0)
        if result.status is QualityStatus.OK:
            assert result.value == pytest.approx(full_hull_epsilon(w.T), abs=1e-12)
        else:
            assert result.value == 0.0
            assert result.status is QualityStatus.RANK_DEFICIENT or full_hull_epsilon(w.T) <= 1e-10
    closure = sum(r.status is QualityStatus.OK for r in compiled)
    assert 10 < closure < 140
    assert not np.any(compiled_statuses(W) == compiled_epa.FAILED)
    assert EpsilonSearch.QHULL not in {r.search for r in compiled}
    assert EpsilonSearch.COMPILED not in {r.search for r in reference}


def degenerate_sets(rng) -> dict[str, np.ndarray]:
    """Wrench sets (6, g) that are rank-deficient, flat, with the origin on (or within
    1e-9 of) their boundary, or with many coplanar points."""
    cube = np.array(np.meshgrid(*[[-1.0, 1.0]] * 6)).reshape(6, -1)
    cross = np.hstack([np.eye(6), -np.eye(6)])
    t = np.linspace(0, 2 * np.pi, 5)[:-1]
    ring = 0.05 * np.stack([np.cos(t), np.sin(t), np.zeros(4)], axis=1)
    tetrahedron = 0.05 / np.sqrt(3) * np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]])
    antipodal = np.array([[0.0, -0.05, 0], [0, 0.05, 0]])
    box = box_grasp()
    sets = {
        "antipodal hard fingers (rank 5)": scaled_wrenches(
            antipodal[None], -antipodal[None], "point", 0.5, 0.0, 8
        )[0],
        "six frictionless contacts (flat)": scaled_wrenches(
            rng.normal(size=(1, 6, 3)), rng.normal(size=(1, 6, 3)), "frictionless", 0, 0, 8
        )[0],
        "hypercube": cube,
        "hypercube, origin off centre": cube + 0.3,
        "hypercube, origin on a facet": cube + np.r_[1.0, np.zeros(5)][:, None],
        "cross-polytope": cross,
        "box grasp": box.primitive_wrenches(8)
        / np.r_[np.ones(3), np.full(3, q.characteristic_length(box))][:, None],
        "coplanar ring of soft fingers": scaled_wrenches(
            ring[None], -ring[None], "soft", 0.5, 0.005, 8
        )[0],
    }
    for edges in (4, 8, 12):
        sets[f"symmetric soft fingers, {edges} edges"] = scaled_wrenches(
            tetrahedron[None], -tetrahedron[None], "soft", 0.5, 0.005, edges
        )[0]
    for trial, shift in enumerate([0.0, -1e-9, 1e-9, -1e-11, 1e-11, 0.0]):
        points = rng.normal(size=(30, 6))
        points[:, 0] = np.abs(points[:, 0]) + shift
        points[: 6 + trial % 3, 0] = shift  # a face of the set lies in w_0 = shift
        sets[f"origin {shift:+.0e} from a face ({trial})"] = points.T
    return sets


def test_compiled_search_on_degenerate_sets(rng):
    """Degenerate wrench sets: the compiled search decides every one that is searched
    (rank 6, not flat) and gives the same status and epsilon as the search on qhull's
    hulls, and the full hull's epsilon (zero: at most EPSILON_TOLERANCE)."""
    statuses = set()
    for name, W in degenerate_sets(rng).items():
        (reference,), (compiled,) = both_searches(W[None])
        assert compiled.status is reference.status, name
        assert compiled.value == pytest.approx(reference.value, rel=1e-12, abs=0.0), name
        if reference.facets > 0:  # searched
            assert compiled_statuses(W[None])[0] != compiled_epa.FAILED, name
            full = full_hull_epsilon(W.T)
            if compiled.status is QualityStatus.OK:
                assert compiled.value == pytest.approx(full, abs=1e-12), name
            else:
                assert compiled.value == 0.0 and full <= q.EPSILON_TOLERANCE, name
        statuses.add(compiled.status)
    assert statuses == {
        QualityStatus.OK,
        QualityStatus.ORIGIN_NOT_INTERIOR,
        QualityStatus.RANK_DEFICIENT,
    }


def test_a_failed_compiled_search_falls_back_to_qhull(rng):
    """A slab 1e-9 thick around the origin: its support points span R^6 for the rank
    test (1e-10) but not for the compiled search's first simplex (heights > 1e-9), so
    the compiled search fails and qhull's search gives the epsilon, that of the full hull.
    """
    points = rng.normal(size=(40, 6))
    points[:, 5] = 1e-9 * rng.uniform(-1.0, 1.0, 40)
    W = points.T[None]
    assert compiled_statuses(W)[0] == compiled_epa.FAILED
    (reference,), (compiled,) = both_searches(W)
    assert compiled == reference  # value, status, rank, facets, message and search: qhull's
    assert compiled.search is EpsilonSearch.QHULL
    assert compiled.status is QualityStatus.OK
    assert compiled.value == pytest.approx(full_hull_epsilon(points), abs=1e-12)
    assert 1e-10 < compiled.value < 1e-9


def test_compiled_search_reports_its_failures():
    """The cross-polytope ``conv(+-e_i)`` has epsilon 1 / sqrt(6); from a start without
    7 affinely independent points the search fails instead of guessing."""
    points = np.vstack([np.eye(6), -np.eye(6)])
    fine = compiled_epa.search(points, np.arange(7), 4, 1e-10, 1e-9)
    assert fine[1] == compiled_epa.OK and fine[0] == pytest.approx(1 / np.sqrt(6), abs=1e-15)
    repeated = np.array([0, 1, 2, 3, 4, 5, 5])
    assert compiled_epa.search(points, repeated, 4, 1e-10, 1e-9)[:2] == (0.0, compiled_epa.FAILED)


def test_new_facets_must_pair_up_on_their_ridges_through_the_new_point():
    """Cones from a new point 9 over a horizon: over the boundary of the simplex {0..5}
    (its 6 ridges) they pair up; without one cone they do not; nor over a pinched
    horizon, two such boundaries sharing the face {0, 1, 2, 3} (whose ridge through 9
    lies in four cones)."""

    def cones(vertex_sets):
        ridges = [sorted(set(v) - {u}) for v in vertex_sets for u in v]
        return np.array([[*r, 9] for r in ridges])

    sphere = cones([range(6)])
    assert compiled_epa.cones_paired(sphere, len(sphere))
    assert not compiled_epa.cones_paired(sphere, len(sphere) - 1)
    pinched = cones([range(6), (0, 1, 2, 3, 7, 8)])
    assert not compiled_epa.cones_paired(pinched, len(pinched))
