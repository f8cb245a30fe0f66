"""Certified LP vertices (statics.solvers.vertex) against HiGHS, and the cases that must fail."""

import numpy as np
import pytest
from scipy.optimize import linprog

from statics.solvers import PiqpProblem, QuadraticProgram
from statics.solvers.vertex import LpBatch, VertexCache


def batch(c, A, b, C, d):
    return LpBatch(
        np.asarray(c, float),
        np.asarray(A, float)[None],
        np.asarray(b, float)[None],
        np.asarray(C, float)[None],
        np.asarray(d, float)[None],
    )


def piqp_optimum(lp: LpBatch, i: int = 0):
    n = len(lp.c)
    free = np.full(n, np.inf)
    program = QuadraticProgram(
        np.zeros((n, n)), lp.c, lp.A[i], lp.b[i], lp.C[i], lp.d[i], -free, free
    )
    solution = PiqpProblem(program).solve()
    assert solution
    return solution.x, solution.z


def highs(lp: LpBatch, i: int = 0):
    r = linprog(lp.c, A_ub=lp.C[i], b_ub=lp.d[i], A_eq=lp.A[i], b_eq=lp.b[i], bounds=(None, None))
    assert r.status == 0
    return r.x


def random_family(rng, N, n=6, p=2, r=14):
    """Bounded feasible LPs: a polytope around a random interior point, random costs and
    equalities through that point, each problem a perturbation of the first."""
    C0, A0, c = rng.normal(size=(r, n)), rng.normal(size=(p, n)), rng.normal(size=n)
    C0 = np.vstack([C0, np.eye(n), -np.eye(n)])  # a box keeps every LP bounded
    C = C0 + 0.02 * rng.normal(size=(N, *C0.shape))
    A = A0 + 0.02 * rng.normal(size=(N, p, n))
    x0 = 0.1 * rng.normal(size=(N, n))
    d = (C @ x0[..., None])[..., 0] + rng.uniform(0.5, 1.5, size=(N, len(C0)))
    b = (A @ x0[..., None])[..., 0]
    return LpBatch(c, A, b, C, d)


def test_certified_vertices_equal_highs_and_piqp(rng):
    lps = random_family(rng, 60)
    cache = VertexCache()

    def solve_one(i):
        return piqp_optimum(lps, i)

    certified, X = cache.solve(lps, solve_one)
    assert certified.mean() > 0.9 and len(cache) >= 1
    for i in np.flatnonzero(certified):
        ref = highs(lps, i)
        np.testing.assert_allclose(X[i], ref, atol=1e-8)
        assert lps.c @ X[i] == pytest.approx(lps.c @ ref, abs=1e-10)
    # A second pass: the kept sets alone certify what the first pass certified.
    again, Y = cache.certify(lps)
    assert again.sum() >= certified.sum() - 2
    both = again & certified
    np.testing.assert_allclose(Y[both], X[both], atol=1e-12)


def test_a_degenerate_vertex_with_a_unique_optimum_is_certified():
    """The apex of a square pyramid: four faces meet where three would fix the point."""
    C = np.array([[1, 0, 1], [-1, 0, 1], [0, 1, 1], [0, -1, 1]], dtype=float)
    lp = batch([0.1, 0.2, -1.0], np.zeros((0, 3)), np.zeros(0), C, np.ones(4))
    x, z = piqp_optimum(lp)
    learned = VertexCache().learn(lp, x, z)
    assert learned is not None
    np.testing.assert_allclose(learned[0], [0, 0, 1], atol=1e-14)
    assert len(learned[1].rows) == 4  # every face of the apex, not just three


def test_a_non_unique_optimum_is_not_certified():
    """max x_1 over the unit square: every point of the edge x_1 = 1 is optimal, so no
    vertex is *the* optimum; the solver's answer must be kept instead."""
    C = np.array([[1, 0], [-1, 0], [0, 1], [0, -1]], dtype=float)
    lp = batch([-1.0, 0.0], np.zeros((0, 2)), np.zeros(0), C, [1, 0, 1, 0])
    x, z = piqp_optimum(lp)
    assert x[0] == pytest.approx(1.0, abs=1e-7)
    assert VertexCache().learn(lp, x, z) is None
    # Tilting the cost makes the corner (1, 1) the unique optimum: now it is certified.
    tilted = batch([-1.0, -1e-3], np.zeros((0, 2)), np.zeros(0), C, [1, 0, 1, 0])
    learned = VertexCache().learn(tilted, *piqp_optimum(tilted))
    assert learned is not None
    np.testing.assert_allclose(learned[0], [1, 1], atol=1e-14)


def test_a_set_is_refused_where_its_vertex_is_not_optimal():
    """The set of the corner (1, 1) certifies that problem; after the cost turns toward
    (1, 0) the same vertex is feasible but not optimal (a negative multiplier), and
    after the cut x_1 + x_2 <= 1.5 moves in, it is infeasible: both refused."""
    C = np.array([[1, 0], [-1, 0], [0, 1], [0, -1], [1, 1]], dtype=float)
    none = (np.zeros((0, 2)), np.zeros(0))
    first = batch([-1.0, -0.5], *none, C, [1, 0, 1, 0, 3])
    cache = VertexCache()
    assert cache.learn(first, *piqp_optimum(first)) is not None
    assert cache.certify(first)[0][0]
    turned = batch([-1.0, 0.5], *none, C, [1, 0, 1, 0, 3])
    assert not cache.certify(turned)[0][0]
    cut = batch([-1.0, -0.5], *none, C, [1, 0, 1, 0, 1.5])
    assert not cache.certify(cut)[0][0]
    solved, X = cache.solve(cut, lambda i: piqp_optimum(cut, i))
    assert solved[0]
    np.testing.assert_allclose(X[0], [1, 0.5], atol=1e-14)
    assert X[0] == pytest.approx(highs(cut), abs=1e-9)


def test_an_infeasible_problem_is_never_certified(rng):
    lps = random_family(rng, 5)
    cache = VertexCache()
    cache.solve(lps, lambda i: piqp_optimum(lps, i))
    assert len(cache) >= 1
    bad = LpBatch(lps.c, lps.A, lps.b, lps.C, lps.d.copy())
    bad.d[:, -1] = -2.0  # -x_n <= -2 against x_n <= 1 + 0.02 noise: no point at all
    ok, _ = cache.certify(bad)
    assert not ok.any()
