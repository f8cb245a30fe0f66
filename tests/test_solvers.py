"""The solver layer: PIQP and HiGHS against KKT conditions and each other, the rank rule,
the PIQP version gate, and the failure policy on every path (a PIQP failure injected
into the contact forces, the least-violation forces, the torque-aware LP and the
capacity LP, and the command line's exit status 3)."""

import dataclasses

import numpy as np
import pytest

import statics
from statics import BudgetStatus, CapacityStatus, ForceStatus, Grasp
from statics.analysis.forces import ContactForceSolver
from statics.cli.main import main
from statics.manipulator.budget import torque_budget
from statics.model.grasp import box_grasp
from statics.solvers import (
    PiqpProblem,
    QpSolver,
    QuadraticProgram,
    SolverStatus,
    dense,
    highs_lp,
    numerical_rank,
    qp_problem,
    rank_from_singular_values,
)
from statics.solvers.family import CHUNK, MAX_PROBE_INTERVAL, solve_certified
from statics.solvers.piqp_ import check_piqp_version


def small_program(b=1.0, h=0.2):
    """``min |x|^2 / 2  s.t.  x_1 + x_2 = b,  x_1 <= h``."""
    return QuadraticProgram(
        np.eye(2),
        np.zeros(2),
        np.array([[1.0, 1.0]]),
        np.array([b]),
        np.array([[1.0, 0.0]]),
        np.array([h]),
        np.full(2, -np.inf),
        np.full(2, np.inf),
    )


def small_qp(**options):
    """``min |x|^2 / 2  s.t.  x_1 + x_2 = 1,  x_1 <= 0.2``: x = (0.2, 0.8), y = -0.8, z = 0.6."""
    return PiqpProblem(small_program(), **options)


@pytest.mark.parametrize("sparse", [False, True])
def test_piqp_qp_meets_its_kkt_conditions(sparse):
    """By hand: stationarity ``x + A^T y + G^T z = 0`` with the active bound."""
    solution = small_qp(sparse=sparse).solve()
    assert solution.status is SolverStatus.OPTIMAL and solution
    np.testing.assert_allclose(solution.x, [0.2, 0.8], atol=1e-8)
    np.testing.assert_allclose(solution.y, [-0.8], atol=1e-7)
    np.testing.assert_allclose(solution.z, [0.6], atol=1e-7)
    assert solution.solver == f"piqp {'sparse' if sparse else 'dense'}"
    assert solution.iterations > 0 and solution.solve_time > 0.0
    with pytest.raises(ValueError):
        solution.x[0] = 1.0  # read-only


def test_resolve_after_update_equals_a_fresh_problem():
    problem = small_qp()
    problem.update(b=np.array([3.0]), h=np.array([-1.0]))
    updated = problem.solve()
    fresh = PiqpProblem(small_program(b=3.0, h=-1.0)).solve()
    np.testing.assert_allclose(updated.x, [-1.0, 4.0], atol=1e-8)
    np.testing.assert_allclose(updated.x, fresh.x, atol=1e-10)


@pytest.mark.parametrize(
    ("solver", "sparse"), [(QpSolver.PIQP, False), (QpSolver.PIQP, True), (QpSolver.DAQP, False)]
)
def test_resolve_reads_what_update_and_solve_give_into_arrays_of_its_own(solver, sparse):
    """``resolve`` is ``update`` then ``solve`` without the duals, which ``duals`` reads
    after; what both hand out is read-only and stays as it was after the next re-solve."""

    def problem():
        return qp_problem(solver, small_program(), sparse=sparse)

    solved = problem()
    solved.update(b=np.array([3.0]), h=np.array([-1.0]))
    solution = solved.solve()
    resolved = problem()
    status, x, iterations = resolved.resolve(b=np.array([3.0]), h=np.array([-1.0]))
    y, z = resolved.duals()
    assert status is solution.status is SolverStatus.OPTIMAL
    assert iterations == solution.iterations > 0
    np.testing.assert_array_equal(x, solution.x)
    np.testing.assert_array_equal(y, solution.y)
    np.testing.assert_array_equal(z, solution.z)
    np.testing.assert_allclose(x, [-1.0, 4.0], atol=1e-8)
    np.testing.assert_allclose(z, [5.0], atol=1e-6)  # x_1 + z = -y, x_2 = -y
    for array in (x, y, z):
        with pytest.raises(ValueError):
            array[0] = 1.0
    kept = [a.copy() for a in (x, y, z)]
    again, x_again, _ = resolved.resolve(b=np.array([1.0]), h=np.array([0.2]))
    assert again is SolverStatus.OPTIMAL
    np.testing.assert_allclose(x_again, [0.2, 0.8], atol=1e-8)
    np.testing.assert_allclose(resolved.duals()[1], [0.6], atol=1e-6)
    for array, before in zip((x, y, z), kept):
        np.testing.assert_array_equal(array, before)  # not PIQP's workspace


def random_lp(rng, n=8, p=3, q=12):
    """A feasible bounded LP: ``min c x  s.t.  A x = b,  G x <= h,  -1 <= x <= 1``."""
    x0 = rng.uniform(-0.5, 0.5, n)
    A, G = rng.normal(size=(p, n)), rng.normal(size=(q, n))
    return rng.normal(size=n), A, A @ x0, G, G @ x0 + rng.uniform(0.1, 1.0, q)


def test_piqp_lp_equals_highs_with_opposite_dual_signs(rng):
    """HiGHS's marginals are d(objective)/d(rhs); PIQP's multipliers enter the Lagrangian
    with a plus sign, so ``y_highs = -y_piqp`` and ``z_highs = -z_piqp``."""
    for _ in range(5):
        c, A, b, G, h = random_lp(rng)
        n = c.size
        bounds = np.full(n, -1.0), np.full(n, 1.0)
        piqp_ = PiqpProblem(QuadraticProgram(np.zeros((n, n)), c, A, b, G, h, *bounds)).solve()
        highs = highs_lp(c, A_ub=G, b_ub=h, A_eq=A, b_eq=b, bounds=(-1.0, 1.0))
        assert piqp_ and highs
        assert c @ piqp_.x == pytest.approx(c @ highs.x, abs=1e-7)
        np.testing.assert_allclose(highs.y, -piqp_.y, atol=1e-5)
        np.testing.assert_allclose(highs.z, -piqp_.z, atol=1e-5)


def test_infeasible_problems_are_answers_of_both_solvers():
    """``x <= -1`` and ``x >= 1``: no point satisfies both."""
    G, h = np.array([[1.0], [-1.0]]), np.array([-1.0, -1.0])
    program = QuadraticProgram(np.zeros((1, 1)), np.ones(1), None, None, G, h, [-np.inf], [np.inf])
    assert PiqpProblem(program).solve().status is SolverStatus.INFEASIBLE
    assert highs_lp(np.ones(1), A_ub=G, b_ub=h, bounds=(None, None)).status is (
        SolverStatus.INFEASIBLE
    )


def test_a_quadratic_program_checks_its_shapes():
    """Every array must fit P's n (and A's p, G's q); a matrix comes with its right-hand
    side; lists become float arrays, float arrays are held as given."""
    P, c, A, b = np.eye(2), np.zeros(2), np.ones((1, 2)), np.ones(1)
    program = QuadraticProgram(P, [0, 0], A, b, x_lower=[-1, -1])
    assert program.dim == 2 and program.A is A and program.G is None and program.x_upper is None
    assert program.c.dtype == float and program.x_lower.tolist() == [-1.0, -1.0]
    for bad, name in [
        (dict(P=np.eye(2)[:1]), "P"),
        (dict(c=np.zeros(3)), "c"),
        (dict(A=np.ones((1, 3))), "A"),
        (dict(b=np.ones(2)), "b"),
        (dict(G=np.ones((2, 2)), h=np.ones(3)), "h"),
        (dict(x_upper=np.ones(3)), "x_upper"),
    ]:
        with pytest.raises(statics.ShapeError, match=name):
            QuadraticProgram(**(dict(P=P, c=c, A=A, b=b) | bad))
    with pytest.raises(statics.InvalidValueError, match="h="):
        QuadraticProgram(P, c, G=np.ones((1, 2)))
    with pytest.raises(statics.InvalidValueError, match="A="):
        QuadraticProgram(P, c, b=np.ones(1))


def test_an_iteration_limit_is_a_failure_and_require_raises():
    solution = small_qp(max_iter=1).solve()
    assert solution.status is SolverStatus.MAX_ITER and solution.status.failed
    with pytest.raises(statics.SolverError, match="max_iter") as err:
        solution.require("small qp")
    assert "small qp" in str(err.value) and err.value.status == solution.raw_status
    assert not SolverStatus.INFEASIBLE.failed and not SolverStatus.OPTIMAL.failed


def test_piqp_version_gate():
    check_piqp_version("0.7.0")
    check_piqp_version("0.10.1")
    for old in ("0.6.4", "0.5.2", "0.4.1", "unknown"):
        with pytest.raises(ImportError, match=r"piqp>=0\.7"):
            check_piqp_version(old)


# --- dense solves -------------------------------------------------------------------------


def test_dense_solve_is_lapacks_lu_solve(rng):
    """``dense.solve`` solves what numpy's solve does (one and several right-hand sides, the
    inputs left unchanged), and answers None on an exactly singular matrix, where numpy
    raises; a matrix singular only to rounding is solved (its answer is the caller's to
    check, as the certificates do with their residual bounds)."""
    for n in (1, 6, 23, 60):
        K, rhs = rng.normal(size=(n, n)), rng.normal(size=(n, 7))
        before = K.copy(), rhs.copy()
        for b in (rhs, rhs[:, 0]):
            x = dense.solve(K, b)
            assert x is not None and x.shape == b.shape
            np.testing.assert_allclose(K @ x, b, atol=1e-9 * np.abs(b).max() * n)
            np.testing.assert_allclose(x, np.linalg.solve(K, b), rtol=1e-12, atol=1e-12)
        np.testing.assert_array_equal(K, before[0])
        np.testing.assert_array_equal(rhs, before[1])
    singular = np.array([[1.0, 2.0], [2.0, 4.0]])
    with pytest.raises(np.linalg.LinAlgError):
        np.linalg.solve(singular, np.ones(2))
    assert dense.solve(singular, np.ones(2)) is None
    assert dense.solve(np.zeros((3, 3)), np.ones((3, 2))) is None
    assert dense.solve(np.eye(3), np.arange(3.0)) is not None


# --- the rank rule ---------------------------------------------------------------------


def test_rank_rule_is_relative(rng):
    """The rank is the same in any unit: singular values count relative to sigma_1 (or to
    the scale of the matrix a difference came from)."""
    U, _ = np.linalg.qr(rng.normal(size=(6, 6)))
    V, _ = np.linalg.qr(rng.normal(size=(9, 9)))
    for s, rank in [
        ([1e3, 1, 1, 1, 1, 1e-6], 6),  # 1e-9 relative: above 1e-10, counted
        ([1e3, 1, 1, 1, 1, 1e-8], 5),  # 1e-11 relative: below, not counted
        ([1e-3, 1e-3, 1e-3, 1e-3, 1e-3, 1e-11], 6),  # 1e-8 relative: counted at any size
        ([1e-15, 1e-15, 1e-15, 1e-15, 1e-15, 1e-27], 5),  # 1e-12 relative
        ([1e-17] * 6, 6),  # a well-conditioned matrix in tiny units
    ]:
        for scale in (1.0, 1e-12, 1e12):
            M = U @ np.hstack([np.diag(s), np.zeros((6, 3))]) @ V.T
            assert numerical_rank(scale * M) == rank
            assert rank_from_singular_values(scale * np.array(s)) == rank
    # Round-off relative to the matrix it came from has rank 0.
    assert rank_from_singular_values(np.full(6, 1e-17), scale=1.0) == 0
    assert numerical_rank(np.zeros((6, 6))) == 0
    assert numerical_rank(np.zeros((6, 0))) == 0
    # Numpy's error where LAPACK fails, not a rank read from its zeroed output.
    broken = np.ones((6, 9))
    broken[2, 3] = np.nan
    with pytest.raises(np.linalg.LinAlgError):
        numerical_rank(broken)


def test_grasp_closure_and_quality_share_the_rank_rule():
    """Two antipodal point contacts: rank 5 everywhere (G, the primitive wrenches, the
    null space of G), by the one rule."""
    grasp = Grasp.from_points_normals([[0, -1, 0], [0, 1, 0]], [[0, 1, 0], [0, -1, 0]], mu=0.5)
    G = grasp.grasp_map()
    assert numerical_rank(G) == grasp.rank() == 5
    assert grasp.internal_force_basis().shape == (6, 1)
    assert statics.force_closure(grasp).rank == 5
    assert statics.ferrari_canny(grasp).rank == 5


# --- the certified re-solve loop --------------------------------------------------------


class BlockFamily:
    """Problems 0..N-1 whose optimum is ``[i]``: the set learned from problem i certifies
    problems i + 1 to i + ``reach`` - 1 (none with reach 1); problem i's own set certifies
    it when ``own``. Records the solves and the probes."""

    dim = 1

    def __init__(self, reach, own=True):
        self.reach, self.own, self.solved, self.probes = reach, own, [], 0

    def solve_one(self, i):
        self.solved.append(i)
        return i

    def certify_kept(self, index):
        return np.zeros(len(index), dtype=bool), np.zeros((0, 1))

    def learn(self, i, optimum):
        assert optimum == i
        return i, (np.array([float(i)]) if self.own else None)

    def certify(self, learned, index):
        self.probes += 1
        ok = (index > learned) & (index < learned + self.reach)
        return ok, index[ok, None].astype(float)


def run_loop(family, count, polish=False):
    certified, X = solve_certified(family, count, family.solve_one, polish)
    np.testing.assert_array_equal(X[certified, 0], np.flatnonzero(certified))
    return certified


def test_the_loop_probes_a_recurring_set_after_every_solve():
    family = BlockFamily(reach=10)
    certified = run_loop(family, 1000)
    assert family.solved == list(range(0, 1000, 10))  # each set certified its next nine
    assert certified.sum() == 900 and not certified[::10].any()  # the solver's answers stay
    polished = BlockFamily(reach=10)
    assert run_loop(polished, 1000, polish=True).all()  # each own set certified its own


def test_the_loop_backs_off_where_no_set_recurs():
    """Every problem has its own set: each is solved once, in order, and the probes that
    certify nothing thin out to one every MAX_PROBE_INTERVAL solves."""
    count = 3 * CHUNK // 2  # two chunks
    family = BlockFamily(reach=1, own=False)
    assert not run_loop(family, count, polish=True).any()
    assert family.solved == list(range(count))
    assert count // MAX_PROBE_INTERVAL <= family.probes <= count // MAX_PROBE_INTERVAL + 6


def test_the_loop_learns_nothing_without_an_optimum():
    family = BlockFamily(reach=10)
    certified, _ = solve_certified(family, 50, lambda i: None, polish=True)
    assert not certified.any() and family.probes == 0


# --- failure injection -----------------------------------------------------------------


def inject_failure(monkeypatch, name, status=SolverStatus.NUMERICAL_ERROR):
    """Every PIQP problem called ``name`` reports ``status`` (after really solving), from
    ``solve`` and from ``resolve``."""
    real_solve, real_resolve = PiqpProblem.solve, PiqpProblem.resolve
    names = []

    def solve(self):
        solution = real_solve(self)
        names.append(self.name)
        if self.name != name:
            return solution
        return dataclasses.replace(solution, status=status, raw_status=-8, message="injected")

    def resolve(self, **data):
        real_status, x, iterations = real_resolve(self, **data)
        names.append(self.name)
        return (real_status if self.name != name else status), x, iterations

    monkeypatch.setattr(PiqpProblem, "solve", solve)
    monkeypatch.setattr(PiqpProblem, "resolve", resolve)
    return names


def infeasible_frictionless_pull():
    """Two frictionless fingers squeezing along y, pulled along x: no forces resist it."""
    grasp = Grasp.from_points_normals(
        [[0, -0.05, 0], [0, 0.05, 0]], [[0, 1, 0], [0, -1, 0]], model="frictionless"
    )
    return grasp, np.array([1.0, 0, 0, 0, 0, 0])


@pytest.mark.parametrize("status", [SolverStatus.NUMERICAL_ERROR, SolverStatus.MAX_ITER])
def test_a_failed_force_solve_is_not_infeasible(monkeypatch, status):
    grasp, w = box_grasp(mu=0.5), np.array([0, 0, -4.9, 0, 0, 0])
    assert ContactForceSolver(grasp).solve(w).status is ForceStatus.OPTIMAL
    names = inject_failure(monkeypatch, "contact forces", status)
    result = ContactForceSolver(grasp).solve(w)
    expected = (
        ForceStatus.MAX_ITER if status is SolverStatus.MAX_ITER else ForceStatus.NUMERICAL_ERROR
    )
    assert result.status is expected and not result
    assert names == ["contact forces"]  # no least-violation solve replaced the failure
    with pytest.raises(statics.NoSolutionError, match=expected.name):
        ContactForceSolver(grasp).solve(w, raise_on_failure=True)


def test_a_real_iteration_limit_reaches_the_force_status():
    grasp, w = box_grasp(mu=0.5), np.array([0, 0, -4.9, 0, 0, 0])
    assert ContactForceSolver(grasp, max_iter=1).solve(w).status is ForceStatus.MAX_ITER


@pytest.mark.parametrize("status", [SolverStatus.NUMERICAL_ERROR, SolverStatus.MAX_ITER])
def test_a_failed_least_violation_solve_is_neither_optimal_nor_infeasible(monkeypatch, status):
    grasp, w = infeasible_frictionless_pull()
    plain = ContactForceSolver(grasp).solve(w)
    assert plain.status is ForceStatus.INFEASIBLE
    np.testing.assert_allclose(plain.residual_wrench, w, atol=1e-6)  # nothing resists it
    names = inject_failure(monkeypatch, "least-violation forces", status)
    failed = ContactForceSolver(grasp).solve(w)
    assert names == ["contact forces", "least-violation forces"]
    assert failed.status not in (ForceStatus.OPTIMAL, ForceStatus.INFEASIBLE)
    assert failed.status.name == status.name


def test_budget_with_a_failed_force_solve_is_solver_failed(monkeypatch, assemblies):
    asm = assemblies["ur5_allegro"]
    inject_failure(monkeypatch, "contact forces")
    b = torque_budget(asm, asm.q_grasp)
    assert b.status is BudgetStatus.SOLVER_FAILED and not b
    assert b.forces.status is ForceStatus.NUMERICAL_ERROR
    assert b.capacity.status is CapacityStatus.BOUNDED  # its own LP ran


def test_budget_with_a_failed_least_violation_solve_is_solver_failed(monkeypatch, assemblies):
    """The frictionless sphere grasp of test_budget slips; with the least-violation solve
    failing it is undecided instead."""
    asm = assemblies["allegro"]
    options = dict(model="frictionless", task_wrench=[0, 0, 0, 0.01, 0, 0])
    assert torque_budget(asm, asm.q_grasp, **options).status is BudgetStatus.SLIPS
    inject_failure(monkeypatch, "least-violation forces")
    b = torque_budget(asm, asm.q_grasp, **options)
    assert b.status is BudgetStatus.SOLVER_FAILED
    assert b.forces.status is ForceStatus.NUMERICAL_ERROR


def test_a_failed_torque_aware_lp_is_not_replaced_by_min_norm_forces(monkeypatch, assemblies):
    asm = assemblies["allegro"]
    plain = torque_budget(asm, asm.q_grasp)
    inject_failure(monkeypatch, "torque-aware forces")
    b = torque_budget(asm, asm.q_grasp, objective="torque_aware")
    assert b.status is BudgetStatus.SOLVER_FAILED
    assert b.forces.status is ForceStatus.NUMERICAL_ERROR
    assert b.forces.objective is statics.BudgetObjective.TORQUE_AWARE
    assert not np.array_equal(b.forces.forces, plain.forces.forces)  # the LP's iterate
    assert torque_budget(asm, asm.q_grasp).status is BudgetStatus.OK  # min-norm: no LP


def fail_the_simplex(monkeypatch):
    """HiGHS, the fallback of every LP, reports a numerical failure too."""
    real = statics.solvers.lp.highs_lp

    def highs_lp(*args, **kwargs):
        solution = real(*args, **kwargs)
        return dataclasses.replace(solution, status=SolverStatus.NUMERICAL_ERROR)

    monkeypatch.setattr(statics.solvers.lp, "highs_lp", highs_lp)


def test_an_lp_that_piqp_cannot_decide_goes_to_the_simplex(monkeypatch, assemblies):
    """PIQP failing on the capacity LP: HiGHS's vertex answers, the same capacity."""
    asm = assemblies["allegro"]
    expected = torque_budget(asm, asm.q_grasp).capacity
    names = inject_failure(monkeypatch, "capacity")
    b = torque_budget(asm, asm.q_grasp)
    assert "capacity" in names
    assert b.capacity.status is CapacityStatus.BOUNDED
    assert b.capacity.value == pytest.approx(expected.value, rel=1e-9)
    assert b.capacity.binding_joints == expected.binding_joints


def test_a_failed_capacity_lp_is_not_no_load(monkeypatch, assemblies):
    asm = assemblies["allegro"]
    inject_failure(monkeypatch, "capacity")
    fail_the_simplex(monkeypatch)
    b = torque_budget(asm, asm.q_grasp)
    assert b.capacity.status is CapacityStatus.SOLVER_FAILED and b.capacity.value == 0.0
    assert "undecided" in b.capacity.binding
    assert b.status is BudgetStatus.OK  # holding is decided without the capacity


def test_a_really_infeasible_capacity_lp_is_no_load(assemblies):
    """Limits of 1 uN m: the hand's own weight is over them, so not even 0 kg is held."""
    asm = assemblies["allegro"]
    b = torque_budget(asm, asm.q_grasp, effort_limits=np.full(asm.model.nv, 1e-6))
    assert b.capacity.status is CapacityStatus.NONE and b.capacity.binding == "no load can be held"
    assert b.status is BudgetStatus.OVER_LIMIT


def test_cli_exits_3_when_the_solver_fails(monkeypatch, capsys, tmp_path):
    inject_failure(monkeypatch, "contact forces")
    out = tmp_path / "budget.json"
    assert main(["budget", "--robot", "allegro", "--json", str(out)]) == 3
    text = capsys.readouterr().out
    assert "Status: SOLVER_FAILED" in text and "not an answer" in text
    assert '"status": "SOLVER_FAILED"' in out.read_text()


def test_cli_with_a_failed_capacity_still_decides(monkeypatch, capsys):
    inject_failure(monkeypatch, "capacity")
    fail_the_simplex(monkeypatch)
    assert main(["budget", "--robot", "allegro"]) == 0
    assert "Capacity: undecided: the capacity LP failed" in capsys.readouterr().out


def test_solver_failure_status_names():
    """The statuses the command line and the JSON document print."""
    assert BudgetStatus.SOLVER_FAILED.name == "SOLVER_FAILED"
    assert CapacityStatus.SOLVER_FAILED.name == "SOLVER_FAILED"
    assert {s.name for s in ForceStatus} >= {"MAX_ITER", "NUMERICAL_ERROR"}
    assert "torque_aware" not in {o.value for o in statics.Objective}
    with pytest.raises(statics.UnknownNameError, match="max_margin"):
        ContactForceSolver(box_grasp(), objective="torque_aware")
