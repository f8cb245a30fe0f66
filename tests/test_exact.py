"""Exact friction cones: the budget's exact answers against an independent second-order-cone
program (cvxpy + Clarabel, built here from Pinocchio), their polyhedral bracket, and
independence from the contacts' tangent axes."""

import numpy as np
import pinocchio as pin
import pytest

import statics

cp = pytest.importorskip("cvxpy")

ROBOTS = ["allegro", "ur5_allegro", "panda", "so101", "z1", "g1_dex3"]
SOCP = {"solver": "CLARABEL", "tol_gap_abs": 1e-12, "tol_gap_rel": 1e-12, "tol_feas": 1e-12}


def configurations(asm, count, seed):
    """q_grasp and ``count`` arm poses within 0.2 rad of it (the hand at its grasp)."""
    rng = np.random.default_rng(seed)
    model = asm.model
    fingers = {j for tip in asm.fingertips for j in tip.joints}
    arm = [model.joints[j].idx_q for j in range(1, model.njoints) if model.names[j] not in fingers]
    Q = np.tile(asm.q_grasp, (count + 1, 1))
    Q[1:, arm] += rng.uniform(-0.2, 0.2, (count, len(arm)))
    return np.clip(Q, model.lowerPositionLimit, model.upperPositionLimit)


def reference(asm, q, held, options):
    """The capacity and the least norm of the forces, by cvxpy from Pinocchio alone:
    G from the contact poses, T = [J_c^T B], g(q), the soft cones of mu / S, gamma / S."""
    model, data = asm.model, asm.model.createData()
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    B = statics.ContactModel.SOFT_FINGER.basis
    G, T = [], []
    for c in held.contacts:
        wMc = data.oMf[c.frame_id] * c.fMc
        G.append(held.wMo.actInv(wMc).toDualActionMatrix() @ B)
        J = c.fMc.inverse().toActionMatrix() @ pin.getFrameJacobian(
            model, data, c.frame_id, pin.LOCAL
        )
        T.append(J.T @ B)
    G, T = np.hstack(G), np.hstack(T)
    g = pin.computeGeneralizedGravity(model, data, q)
    lim = np.asarray(asm.effort_limits)
    mu, gamma = options.mu / options.safety_factor, options.gamma / options.safety_factor
    per_kg = np.r_[held.wMo.rotation.T @ model.gravity.linear, np.zeros(3)]
    f, y = cp.Variable(G.shape[1]), cp.Variable()

    def cones():
        out = []
        for i in range(len(held.contacts)):
            fx, fy, fz, mz = f[4 * i], f[4 * i + 1], f[4 * i + 2], f[4 * i + 3]
            out += [cp.norm(cp.hstack([fx, fy])) <= mu * fz, cp.abs(mz) <= gamma * fz]
        return out

    joints = [cp.abs(g + T @ f) <= lim]
    capacity = cp.Problem(cp.Maximize(y), [G @ f + y * per_kg == 0, y >= 0, *joints, *cones()])
    capacity.solve(**SOCP)
    forces = cp.Problem(
        cp.Minimize(cp.sum_squares(f)), [G @ f == -options.object_mass * per_kg, *cones()]
    )
    forces.solve(**SOCP)
    norm = np.sqrt(forces.value) if forces.status.startswith("optimal") else np.inf
    return float(y.value), float(norm)


def exact_budget(asm, q, held):
    return statics.torque_budget(asm, q, held, cone="exact", passive_internal_forces="allow")


@pytest.mark.parametrize("name", ROBOTS)
def test_exact_answers_equal_an_independent_socp(assemblies, name):
    asm = assemblies[name]
    held = asm.place_object(asm.q_grasp)
    for q in configurations(asm, 3, seed=ROBOTS.index(name)):
        b = exact_budget(asm, q, held)
        capacity, norm = reference(asm, q, held, b.options)
        assert b.capacity.value == pytest.approx(capacity, rel=1e-6, abs=1e-9)
        if b.forces.status is statics.ForceStatus.OPTIMAL:
            assert np.linalg.norm(b.forces.forces) == pytest.approx(norm, rel=1e-6)
        else:  # no forces in the cones: the reference finds none either
            assert b.forces.status is statics.ForceStatus.INFEASIBLE and norm == np.inf
        inner, outer = b.bracket.capacity
        assert inner - 1e-9 <= b.capacity.value <= outer + 1e-9
        o_inner, o_outer = b.bracket.objective
        assert o_outer - 1e-9 <= b.bracket.exact <= o_inner + 1e-9  # min-norm: a minimum


@pytest.mark.slow
@pytest.mark.parametrize("name", ROBOTS)
def test_exact_answers_at_twenty_random_configurations(assemblies, name):
    asm = assemblies[name]
    held = asm.place_object(asm.q_grasp)
    for q in configurations(asm, 20, seed=7)[1:]:
        b = exact_budget(asm, q, held)
        capacity, _ = reference(asm, q, held, b.options)
        assert b.capacity.value == pytest.approx(capacity, rel=1e-6, abs=1e-9)
        inner, outer = b.bracket.capacity
        assert inner - 1e-9 <= b.capacity.value <= outer + 1e-9


def turned(held, angles):
    """The same contacts with their tangent axes turned about their normals."""
    contacts = tuple(
        statics.FingerContact(
            c.frame, c.frame_id, c.fMc * pin.SE3(pin.utils.rotate("z", a), np.zeros(3)), c.name
        )
        for c, a in zip(held.contacts, angles)
    )
    return statics.HeldObject(held.wMo, contacts, held.description)


@pytest.mark.parametrize("name", ["ur5_allegro", "panda", "so101"])
def test_exact_answers_do_not_depend_on_the_tangent_axes(assemblies, rng, name):
    """Physics has no tangent axis: turning each contact's axes about its normal changes no
    exact number; the polygons' answers do change (the check can fail)."""
    asm = assemblies[name]
    held = asm.place_object(asm.q_grasp)
    exact = exact_budget(asm, asm.q_grasp, held)
    moved = []
    for _ in range(3):
        other = turned(held, rng.uniform(-np.pi, np.pi, len(held.contacts)))
        b = exact_budget(asm, asm.q_grasp, other)
        assert b.capacity.value == pytest.approx(exact.capacity.value, rel=1e-7)
        assert b.bracket.exact == pytest.approx(exact.bracket.exact, rel=1e-7)
        np.testing.assert_allclose(b.tau, exact.tau, atol=1e-6)
        polygons = statics.torque_budget(asm, asm.q_grasp, other, passive_internal_forces="allow")
        moved.append(polygons.capacity.value)
    inner = statics.torque_budget(asm, asm.q_grasp, held, passive_internal_forces="allow")
    assert max(abs(v - inner.capacity.value) for v in moved) > 1e-6


def test_the_sweep_s_object_frame_does_not_change_the_exact_capacity(assemblies, rng):
    """The object frame carried by the hand or aligned with the world: the same exact
    capacity (the contacts' tangent axes differ), as the budget's."""
    asm = assemblies["ur5_allegro"]
    Q = configurations(asm, 4, seed=3)
    held = asm.place_object(Q[0])
    aligned = statics.HeldObject(pin.SE3(np.eye(3), held.wMo.translation), held.contacts)
    carried = statics.sweep(asm, Q, held, cone="exact")
    world = statics.sweep(asm, Q, aligned, cone="exact")
    np.testing.assert_allclose(world.capacity, carried.capacity, rtol=1e-7)
    for i in (0, len(Q) - 1):
        b = statics.torque_budget(asm, Q[i], carried.held(i), carried.options)
        assert b.capacity.value == pytest.approx(carried.capacity[i], rel=1e-7)


def test_exact_force_closure_agrees_with_an_independent_socp():
    from statics.model.grasp import box_grasp

    for mu in (0.2, 0.5):
        grasp = box_grasp(mu=mu, gamma=0.005)
        internal = statics.strictly_internal_force(grasp, approximation="exact")
        m = grasp.dim
        f, s = cp.Variable(m), cp.Variable()
        cons = [grasp.grasp_map() @ f == 0]
        for i, c in enumerate(grasp.contacts):
            fx, fy, fz, mz = f[4 * i], f[4 * i + 1], f[4 * i + 2], f[4 * i + 3]
            cons += [
                cp.norm(cp.hstack([fx, fy])) <= c.mu * (fz - s),
                cp.abs(mz) <= c.gamma * (fz - s),
                fz <= 1,
            ]
        cp.Problem(cp.Maximize(s), cons).solve(**SOCP)
        assert internal.margin == pytest.approx(float(s.value), abs=1e-7)
        assert bool(statics.force_closure(grasp, approximation="exact")) is internal.exists


def test_the_readmes_table_of_default_against_exact(assemblies):
    """The README's table of inner, exact and outer capacities at q_grasp is the library's."""
    from pathlib import Path

    text = (Path(__file__).parents[1] / "README.md").read_text()
    lines = text.split("<!-- exact-cone table -->\n", 1)[1].splitlines()
    table = lines[2 : next(i for i, line in enumerate(lines) if not line.startswith("|"))]
    rows = [line.strip("|").split("|") for line in table]
    assert [r[0].strip() for r in rows] == list(statics_robots())
    for cells in rows:
        name, inner, exact, ratio, outer = (c.strip() for c in cells)
        asm = assemblies[name]
        b = statics.torque_budget(asm, asm.q_grasp, cone="exact")
        low, high = b.bracket.capacity
        assert (inner, exact, outer) == tuple(f"{v:.4f}" for v in (low, b.capacity.value, high))
        assert ratio == f"{low / b.capacity.value:.3f}"


def statics_robots():
    import robots

    return robots.available()
