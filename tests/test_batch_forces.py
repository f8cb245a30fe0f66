"""Batch contact forces: certified active sets against Clarabel and one-by-one solves,
a candidate built to fail its certificate, infeasible and max-margin batches, the cap;
the active-set cache itself (statics.solvers.ActiveSetCache) on the min-norm family."""

import numpy as np
import pytest

from statics import ContactForceSolver, ForceStatus, Grasp
from statics.analysis.forces import (
    ACTIVE_SET_CAPACITY,
    SOLUTION_TOLERANCE,
    SPARSE_ABOVE_DIM,
    UNLOADED_FORCE,
    ContactForces,
)
from statics.solvers import ActiveSetCache, Block, PiqpProblem, QuadraticProgram
from tests.test_forces import clarabel_solve


def sphere_grasp(k: int, rng, model: str = "soft") -> Grasp:
    p = rng.normal(size=(k, 3))
    p *= 0.05 / np.linalg.norm(p, axis=1, keepdims=True)
    return Grasp.from_points_normals(p, -p, model=model, mu=0.6, gamma=0.005)


def smooth_wrenches(count: int) -> np.ndarray:
    """Gravity on 0.3 kg turning slowly in the object frame, plus a small torque."""
    t = np.linspace(0.0, 0.5, count)
    g = 0.3 * 9.81 * np.stack([np.sin(t), 0.3 * np.sin(2 * t), -np.cos(t)], axis=1)
    return np.hstack([g, 0.002 * np.stack([np.cos(t), np.sin(t), t], axis=1)])


def min_norm_family(grasp: Grasp, edges: int):
    """The min-norm QP that ``ContactForceSolver(grasp, edges=edges)`` solves, in PIQP
    (the same problem: torque rows divided by the largest contact distance, ``f_z >= 0``,
    its interface), and its family in ``b = -w`` as an :class:`ActiveSetCache` with the
    solver's tolerances: the cache, and ``w -> (f, z)`` (PIQP's optimum and the
    multipliers of ``H f <= 0``)."""
    G, H, m = grasp.grasp_map(), grasp.face_matrix(edges), grasp.dim
    rows = np.r_[np.ones(3), np.full(3, 1.0 / np.abs(G[3:]).max())]
    lower = np.full(m, -np.inf)
    lower[[s.start + c.model.normal_index for s, c in zip(grasp.slices, grasp.contacts)]] = 0.0
    upper = np.full(m, np.inf)
    program = QuadraticProgram(
        np.eye(m), np.zeros(m), rows[:, None] * G, np.zeros(6), H, np.zeros(len(H)), lower, upper
    )
    problem = PiqpProblem(program, sparse=m > SPARSE_ABOVE_DIM)
    blocks, row = [], 0
    for entries, cone in zip(grasp.slices, grasp.cones(edges)):
        blocks.append(Block(entries, slice(row, row + len(cone.faces)), cone.span))
        row += len(cone.faces)
    cache = ActiveSetCache(
        np.eye(m),
        G,
        H,
        np.zeros(len(H)),
        blocks,
        SOLUTION_TOLERANCE,
        UNLOADED_FORCE,
        ACTIVE_SET_CAPACITY,
    )

    def solve(w):
        problem.update(b=-rows * w)
        solution = problem.solve()
        assert solution
        return solution.x, solution.z

    return cache, solve


@pytest.mark.parametrize("solver", ["piqp", "daqp"])
def test_batch_equals_single_solves_and_clarabel(rng, solver):
    grasp = sphere_grasp(4, rng)
    qp = ContactForceSolver(grasp, edges=8, solver=solver)
    W = np.vstack(
        [smooth_wrenches(300), rng.normal(size=(100, 6)) * np.r_[np.ones(3), 0.01 * np.ones(3)]]
    )
    batch = qp.solve_many(W)
    assert len(batch) == 400 and batch.forces.shape == (400, grasp.dim)
    assert batch.certified.sum() > 200  # the certified path answered most of them
    single = ContactForceSolver(grasp, edges=8, solver=solver)
    for i in range(0, 400, 7):
        one = single.solve(W[i])
        item = batch[i]
        assert isinstance(item, ContactForces) and item.status is one.status
        if not one:
            continue
        scale = max(1.0, np.abs(one.forces).max())
        np.testing.assert_allclose(item.forces, one.forces, atol=1e-5 * scale)
        np.testing.assert_allclose(item.friction_utilisation, batch.friction_utilisation[i])
    for i in np.flatnonzero(batch.certified)[::25]:
        status, f_ref, _ = clarabel_solve(grasp, W[i], 8, "inner")
        assert status == "Solved"
        np.testing.assert_allclose(batch.forces[i], f_ref, atol=1e-7)  # certified: exact
        assert np.abs(batch.residual_wrench[i]).max() < 1e-8
        assert batch.margin[i] >= -1e-8


def test_a_candidate_from_another_wrench_fails_its_certificate(rng):
    """The active set of one wrench, solved for a very different wrench, gives the KKT
    point of the wrong set: its multipliers or its cone constraints are violated, and the
    certificate says no. For the wrench it came from it says yes."""
    grasp = sphere_grasp(4, rng)
    qp = ContactForceSolver(grasp, edges=8)
    w_a, w_b = np.array([0, 0, -3.0, 0, 0, 0]), np.array([2.0, -1.0, 1.0, 0.01, 0, 0])
    first = qp.solve_many(w_a[None], polish=True)  # w_a's own set, learned and proven on it
    assert first.certified[0] and qp.kept_active_sets == 1
    batch = qp.solve_many(np.vstack([w_a, w_b]))  # that set is tried on both first
    assert batch.certified.tolist() == [True, False] and qp.kept_active_sets == 1
    alone = ContactForceSolver(grasp, edges=8).solve(w_a)
    np.testing.assert_allclose(batch.forces[0], alone.forces, atol=1e-5)
    # The rejected candidate is really not optimal: Clarabel's optimum differs.
    _, f_ref, _ = clarabel_solve(grasp, w_b, 8, "inner")
    assert batch.forces[1] == pytest.approx(f_ref, abs=1e-5)


def test_infeasible_and_max_margin_batches_go_to_the_solver(rng):
    grasp = Grasp.from_points_normals(
        [[0, -0.05, 0], [0, 0.05, 0]], [[0, 1, 0], [0, -1, 0]], model="frictionless"
    )
    W = np.array([[1.0, 0, 0, 0, 0, 0], [0, 1.0, 0, 0, 0, 0]])
    batch = ContactForceSolver(grasp).solve_many(W)
    assert batch.status.tolist() == [ForceStatus.INFEASIBLE, ForceStatus.OPTIMAL]
    assert not batch.certified.any()  # rank 5: no active sets are kept
    np.testing.assert_allclose(batch.residual_wrench[0], W[0], atol=1e-6)
    soft = sphere_grasp(4, rng)
    qp = ContactForceSolver(soft, objective="max_margin", max_normal_force=10.0)
    Wm = smooth_wrenches(20)
    batch = qp.solve_many(Wm)
    assert not batch.certified.any()
    for i in (0, 19):
        assert batch.margin[i] == pytest.approx(qp.solve(Wm[i]).margin, abs=1e-7)


def test_normal_bounds_and_weights_in_the_certified_path(rng):
    grasp = sphere_grasp(4, rng)
    weights = rng.uniform(0.5, 2.0, grasp.dim)
    qp = ContactForceSolver(grasp, normal_bounds=(0.5, 4.0), weights=weights)
    W = smooth_wrenches(200)
    batch = qp.solve_many(W)
    assert batch.certified.sum() > 100
    normals = batch.forces[:, 2::4]
    assert normals.min() >= 0.5 - 1e-8 and normals.max() <= 4.0 + 1e-8
    for i in np.flatnonzero(batch.certified)[::40]:
        one = qp.solve(W[i])
        np.testing.assert_allclose(batch.forces[i], one.forces, atol=1e-5)


def test_the_cache_is_capped(rng):
    """With polish every answer of the QP solver teaches its set: more wrenches than the
    capacity go to the solver, and the sets kept stay at the capacity."""
    grasp = sphere_grasp(8, rng)
    qp = ContactForceSolver(grasp, edges=8)
    assert qp.kept_active_sets == 0
    W = rng.normal(size=(300, 6)) * np.r_[np.ones(3), 0.02 * np.ones(3)]
    half = qp.solve_many(W[:150], polish=True)
    assert 0 < qp.kept_active_sets <= ACTIVE_SET_CAPACITY
    rest = qp.solve_many(W[150:], polish=True)
    solved = sum(int((b.optimal & (b.iterations > 0)).sum()) for b in (half, rest))
    assert solved > ACTIVE_SET_CAPACITY + 20  # more sets were learned; the cap held
    assert qp.kept_active_sets == ACTIVE_SET_CAPACITY


def test_a_learned_set_misread_from_the_solver_is_repaired():
    """A weakly active face read wrongly from PIQP's multipliers gives a set that fails on
    its own wrench (the case built to fail); learned with the wrench, the set is corrected
    (most often) until its certificate holds, and its forces are the optimum."""
    grasp = sphere_grasp(12, np.random.default_rng(1))
    cache, solve = min_norm_family(grasp, 16)
    misread = repaired = 0
    for w in smooth_wrenches(200):
        f, z = solve(w)
        naive = cache.learn(f, z)
        if cache.certify(naive, -w[None])[0][0]:
            continue
        misread += 1
        key = cache.learn(f, z, -w)
        ok, x = cache.certify(key, -w[None])
        if ok[0]:
            assert key != naive
            # min |f|^2 projects 0 onto the feasible set: any feasible g has
            # |g - f*|^2 <= |g|^2 - |f*|^2, here Clarabel's and PIQP's (the problem is flat
            # in the torsions: their forces differ from f* by up to 1e-5 N m)
            for g in (clarabel_solve(grasp, w, 16, "inner")[1], f):
                assert np.sum((g - x[0]) ** 2) <= g @ g - x[0] @ x[0] + 1e-10
            repaired += 1
    assert misread >= 10 and repaired >= misread // 2, (misread, repaired)


def test_the_certificate_refuses_a_wrench_beyond_its_residual_bound(rng):
    """The cones are scale-invariant, so a set certifying ``w`` meets every inequality at
    ``s w`` (it certifies 100 w, with 100 times the forces); at s = 1e9 the bound on its
    KKT residual exceeds the tolerance: refused."""
    cache, solve = min_norm_family(sphere_grasp(4, rng), 8)
    w = np.array([0.3, -0.2, -3.0, 0.001, 0.0, 0.002])
    key = cache.learn(*solve(w), -w)
    ok, X = cache.certify(key, -np.vstack([w, 100 * w, 1e9 * w]))
    assert ok.tolist() == [True, True, False]
    np.testing.assert_allclose(X[1], 100 * X[0], rtol=1e-12, atol=1e-12)


def test_polished_answers_do_not_depend_on_the_wrenches_before_them(rng):
    """With polish, every optimum is the exact one of its active set, so a wrench gets the
    same forces (to rounding) alone or after others; PIQP's own answers differ from them
    by more than rounding (what the polish removes)."""
    grasp = sphere_grasp(4, rng)
    W = rng.normal(size=(60, 6)) * np.r_[np.ones(3), 0.01 * np.ones(3)]
    batch = ContactForceSolver(grasp, edges=8).solve_many(W, polish=True)
    optimal = batch.optimal
    assert optimal.sum() > 30 and np.all(batch.certified[optimal])
    largest_gap = 0.0
    for i in np.flatnonzero(optimal)[::5]:
        alone = ContactForceSolver(grasp, edges=8).solve_many(W[i : i + 1], polish=True)
        plain = ContactForceSolver(grasp, edges=8).solve(W[i])
        scale = max(1.0, np.abs(alone.forces).max())
        assert alone.certified[0]
        np.testing.assert_allclose(batch.forces[i], alone.forces[0], atol=1e-12 * scale)
        largest_gap = max(largest_gap, np.abs(plain.forces - alone.forces[0]).max() / scale)
    assert 1e-12 < largest_gap < 1e-6


def test_a_polished_single_solve_is_the_batch_s_exact_optimum(rng):
    """``solve(w, polish=True)`` gives the polished batch's exact optimum (to rounding),
    Clarabel's to its accuracy, with the residual and margin of those forces; where
    nothing is polished (max-margin, a grasp of rank < 6, whose cache keeps no sets) it is
    the plain solve."""
    grasp = sphere_grasp(4, rng)
    W = rng.normal(size=(40, 6)) * np.r_[np.ones(3), 0.01 * np.ones(3)]
    batch = ContactForceSolver(grasp, edges=8).solve_many(W, polish=True)
    polished = 0
    for i in np.flatnonzero(batch.optimal)[:12]:
        one = ContactForceSolver(grasp, edges=8).solve(W[i], polish=True)
        plain = ContactForceSolver(grasp, edges=8).solve(W[i])
        scale = max(1.0, np.abs(one.forces).max())
        np.testing.assert_allclose(one.forces, batch.forces[i], atol=1e-12 * scale)
        assert one.status is ForceStatus.OPTIMAL and one.iterations == plain.iterations
        residual = grasp.grasp_map() @ one.forces + W[i]
        np.testing.assert_allclose(one.residual_wrench, residual, rtol=0, atol=1e-14 * scale)
        assert np.abs(residual).max() < 1e-12 * scale  # the exact optimum balances the load
        assert one.margin == pytest.approx(-np.max(grasp.face_matrix(8) @ one.forces), abs=1e-15)
        assert not one.forces.flags.writeable and one.forces.base is None
        status, f_ref, _ = clarabel_solve(grasp, W[i], 8, "inner")
        assert status == "Solved"
        np.testing.assert_allclose(one.forces, f_ref, atol=1e-7)
        polished += bool(np.abs(one.forces - plain.forces).max() > 1e-13 * scale)
    assert polished > 6  # PIQP's answers moved to the exact optima
    w = np.array([0.0, 0.0, -3.0, 0.0, 0.0, 0.0])
    flat = Grasp.from_points_normals([[0, -1, 0], [0, 1, 0]], [[0, 1, 0], [0, -1, 0]], mu=0.5)
    along = np.array([0.0, 1.0, 0.0, 0.0, 0.0, 0.0])
    for make, wrench in (
        (
            lambda: ContactForceSolver(grasp, edges=8, objective="max_margin", max_normal_force=50),
            w,
        ),
        (lambda: ContactForceSolver(flat, edges=8), along),
    ):
        np.testing.assert_array_equal(
            make().solve(wrench, polish=True).forces, make().solve(wrench).forces
        )


def test_solve_many_on_a_rigid_attachment_fixes_the_forces_by_the_wrench(rng):
    """One rigid attachment (any wrench, no cone): ``G`` is square and invertible, so
    the forces are ``-G^-1 w`` whichever solve gives them, and the margin is inf (no
    face to be near); the batch's certified re-solves must say so too."""
    import pinocchio as pin

    from statics import Contact

    R = pin.rpy.rpyToMatrix(0.3, -0.2, 0.5)
    grasp = Grasp([Contact(pin.SE3(R, np.array([0.02, -0.01, 0.1])), model="rigid")])
    W = rng.normal(size=(6, 6))
    batch = ContactForceSolver(grasp).solve_many(W)
    assert batch.certified.any()  # the re-solve path ran
    expected = -np.linalg.solve(grasp.grasp_map(), W.T).T
    np.testing.assert_allclose(batch.forces, expected, atol=1e-7)
    assert np.all(batch.margin == np.inf)
    assert all(s is ForceStatus.OPTIMAL for s in batch.status)
