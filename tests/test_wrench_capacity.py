"""The wrench capacity against independent computations.

``W(q)``: the extra wrenches (world axes, at the object's centre) that the grasp resists
on top of the object's weight, with forces in the design cones within every effort
limit. Checked here: its extents against a plain HiGHS LP built from Pinocchio alone
(edge-spanned friction pyramids, world-frame equilibrium, point Jacobians), the budget's
mass capacity as the extent along gravity, the margins against brute force over 2,000
directions, the rigid attachment's force polytope against pycapacity's (Skuric, Padois
and Daney 2021) and against the support LPs' own hull, exact cones inside their
polygons' bracket, and MuJoCo under the predicted largest downward push.
"""

import json

import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import linprog, minimize
from scipy.spatial import ConvexHull

import robots
import statics
from statics import CapacityStatus, WrenchStatus
from statics.analysis.quality import SearchStatus, hull_search, simplex_directions
from statics.manipulator.budget.capacity import capacity_lps
from statics.manipulator.wrench_capacity import AXES, SliceOracle, SlicePart
from statics.solvers import PiqpProblem, QuadraticProgram, SolverStatus, solve_lp

MU, GAMMA, S, EDGES = 0.5, 0.005, 2.0, 8
EXAMPLES = "robots/specs/examples/"


@pytest.fixture(scope="module")
def attached():
    """The two arms with a rigid attachment (example specs), by name."""
    return {name: robots.load(f"{EXAMPLES}{name}.toml") for name in ("panda_payload", "ur5_tool")}


def contact_edges(soft: bool) -> np.ndarray:
    """The edge wrenches (6, E) of one contact's inner pyramid in its own frame: the
    ``EDGES``-gon on the cone of ``mu / S`` (edges at ``2 pi j / EDGES`` from the x axis),
    each with the torsion ``+-gamma / S`` about the normal for a soft finger."""
    t = 2.0 * np.pi * np.arange(EDGES) / EDGES
    disc = np.stack([MU / S * np.cos(t), MU / S * np.sin(t), np.ones(EDGES)])
    if not soft:
        return np.vstack([disc, np.zeros((3, EDGES))])
    torsion = np.zeros((3, 2 * EDGES))
    torsion[2] = np.r_[np.full(EDGES, GAMMA / S), np.full(EDGES, -GAMMA / S)]
    return np.vstack([np.tile(disc, 2), torsion])


def independent_extent(
    assembly, q: np.ndarray, direction: np.ndarray, mass: float, soft: bool
) -> float:
    """``max y`` with ``y direction`` resisted by contacts whose wrenches are nonnegative
    sums of their edges (:func:`contact_edges`), world-frame equilibrium at the object's
    centre, ``|g + sum J_i^T w_i| <= limits`` (``J_i`` the contact frame's 6-D
    Jacobian): HiGHS on data from Pinocchio alone."""
    model, data = assembly.model, assembly.model.createData()
    held = assembly.place_object(q)
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    g = pin.computeGeneralizedGravity(model, data, q)
    edges_c = contact_edges(soft)
    p_o = held.wMo.translation
    on_object, torque = [], []
    for c in held.contacts:
        wMc = data.oMf[c.frame_id] * c.fMc
        R = wMc.rotation
        force, moment = R @ edges_c[:3], R @ edges_c[3:]  # world axes, at the contact
        r = wMc.translation - p_o
        on_object.append(np.vstack([force, np.cross(r, force.T).T + moment]))
        J_f = pin.getFrameJacobian(model, data, c.frame_id, pin.LOCAL_WORLD_ALIGNED)
        offset = wMc.translation - data.oMf[c.frame_id].translation
        J_v = J_f[:3] - pin.skew(offset) @ J_f[3:]  # the contact point's velocity
        torque.append(J_v.T @ force + J_f[3:].T @ moment)  # (nv, E) per unit edge
    n = sum(block.shape[1] for block in on_object) + 1  # every edge's weight >= 0, then y
    A_eq = np.hstack([*on_object, direction[:, None]])
    b_eq = -np.r_[mass * model.gravity.linear, np.zeros(3)]
    T = np.hstack([*torque, np.zeros((len(g), 1))])
    limits = np.asarray(assembly.effort_limits, dtype=float)
    c = np.zeros(n)
    c[-1] = -1.0
    tight = {"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10}
    found = linprog(
        c,
        A_ub=np.vstack([T, -T]),
        b_ub=np.r_[limits - g, limits + g],
        A_eq=A_eq,
        b_eq=b_eq,
        bounds=[(0.0, None)] * n,
        method="highs",
        options=tight,
    )
    assert found.status == 0, found.message
    return float(found.x[-1])


def unit(rows: np.ndarray) -> np.ndarray:
    return rows / np.linalg.norm(rows, axis=1, keepdims=True)


@pytest.mark.parametrize(
    ("name", "model"), [("panda", "soft"), ("ur5_allegro", "soft"), ("ur5_allegro", "point")]
)
def test_extents_equal_an_independent_highs_lp(assemblies, rng, name, model):
    assembly = assemblies[name]
    q = assembly.q_grasp
    capacity = statics.wrench_capacity(  # the passive squeeze allowed, as the LP allows it
        assembly, q, model=model, mu=MU, gamma=GAMMA, edges=EDGES, passive_internal_forces="allow"
    )
    directions = np.vstack([AXES, unit(rng.normal(size=(8, 6)))])
    found = capacity.support(directions)
    mass = capacity.options.object_mass
    for u, value, status in zip(directions, found.value, found.status):
        assert status is CapacityStatus.BOUNDED
        expected = independent_extent(assembly, q, u, mass, soft=model == "soft")
        assert value == pytest.approx(expected, rel=1e-7, abs=1e-9)
    assert np.array_equal(capacity.axes.value, found.value[: len(AXES)])


@pytest.mark.parametrize("name", ["allegro", "ur5_allegro", "panda", "so101", "z1", "g1_dex3"])
def test_the_budget_capacity_is_the_extent_along_gravity(assemblies, name):
    """One concept, one implementation: m + rho(g / |g|) / |g| is the mass capacity."""
    assembly = assemblies[name]
    q = assembly.q_grasp
    budget = statics.torque_budget(assembly, q)
    capacity = statics.wrench_capacity(assembly, q)
    assert capacity.status is WrenchStatus.HELD
    g = assembly.model.gravity.linear
    down = np.r_[g / np.linalg.norm(g), np.zeros(3)]
    extent = capacity.support(down[None])
    kg = budget.options.object_mass + extent.value[0] / np.linalg.norm(g)
    assert kg == pytest.approx(budget.capacity.value, rel=1e-9)
    assert extent.capacity(0).binding_joints == budget.capacity.binding_joints


def test_a_load_not_held(assemblies):
    """Too heavy: not held, no margin; pushing it down more holds nothing, and the
    largest push up that holds it is at least its excess weight."""
    assembly = assemblies["panda"]
    budget = statics.torque_budget(assembly, assembly.q_grasp, object_mass=20.0)
    capacity = statics.wrench_capacity(assembly, assembly.q_grasp, object_mass=20.0)
    assert budget.capacity.value < 20.0  # the case is built not to hold
    assert capacity.status is WrenchStatus.NOT_HELD and capacity.utilisation > 1.0
    assert capacity.force_margin.value == 0.0 and capacity.torque_margin.value == 0.0
    assert capacity.force_margin.status is SearchStatus.NOT_INTERIOR
    g = np.linalg.norm(assembly.model.gravity.linear)
    up, down = capacity.axes.capacity(4), capacity.axes.capacity(5)  # +Fz, -Fz
    assert down.status is CapacityStatus.NONE
    assert up.status is CapacityStatus.BOUNDED
    assert up.value >= (20.0 - budget.capacity.value) * g * (1.0 - 1e-9)


@pytest.mark.parametrize("name", ["ur5_allegro", "panda"])
def test_margins_against_brute_force(assemblies, name):
    """Extents along 2,000 random force (torque) directions never fall below the margin's
    lower bound; a descent on the sphere from the smallest of them (Nelder-Mead on two
    angles, extents only) ends within 1e-6 of it."""
    assembly = assemblies[name]
    capacity = statics.wrench_capacity(assembly, assembly.q_grasp)
    directions = unit(np.random.default_rng(7).normal(size=(2000, 3)))
    parts = ((capacity.force_margin, slice(0, 3)), (capacity.torque_margin, slice(3, 6)))
    for margin, columns in parts:
        assert margin.status is SearchStatus.CONVERGED
        assert margin.upper - margin.lower <= 1e-6 * margin.upper

        def extents(U: np.ndarray, columns: slice = columns) -> np.ndarray:
            W = np.zeros((len(U), 6))
            W[:, columns] = U
            return capacity.support(W).value

        found = extents(directions)
        assert found.min() >= margin.lower * (1.0 - 1e-9)

        def along(angles: np.ndarray) -> float:
            theta, phi = angles
            u = np.array([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)])
            return float(extents(u[None])[0])

        best = directions[found.argmin()]
        start = np.array([np.arccos(np.clip(best[2], -1.0, 1.0)), np.arctan2(best[1], best[0])])
        descent = minimize(
            along, start, method="Nelder-Mead", options={"xatol": 1e-9, "fatol": 1e-12}
        )
        assert descent.fun >= margin.lower * (1.0 - 1e-9)
        assert descent.fun <= margin.value * (1.0 + 1e-6)


def test_a_margin_check_that_can_fail(assemblies):
    """The brute-force check catches a margin that is too large: along the weakest
    direction the extent is below 1.01 times the margin."""
    assembly = assemblies["panda"]
    capacity = statics.wrench_capacity(assembly, assembly.q_grasp)
    weakest = np.r_[capacity.force_margin.weakest, np.zeros(3)]
    assert capacity.support(weakest[None]).value[0] < 1.01 * capacity.force_margin.value


def arm_configurations(assembly, count: int, rng: np.random.Generator) -> np.ndarray:
    """Configurations drawn within the joint limits (the arm's joints; the rest as q_grasp)."""
    model = assembly.model
    low, high = model.lowerPositionLimit, model.upperPositionLimit
    Q = np.tile(assembly.q_grasp, (count, 1))
    arm = [model.joints[j].idx_q for j in range(1, model.njoints) if "finger" not in model.names[j]]
    Q[:, arm] = rng.uniform(low[arm], high[arm], size=(count, len(arm)))
    return Q


def pycapacity_vertices(assembly, q: np.ndarray) -> np.ndarray:
    """pycapacity's force polytope of the arm at its attachment point, gravity as the bias
    (the forces the robot applies), from Pinocchio's Jacobian and gravity torques."""
    pycapacity = pytest.importorskip("pycapacity.robot")
    model, data = assembly.model, assembly.model.createData()
    frame = assembly.place_object(q).contacts[0].frame_id
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    J = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)[:3]
    g = pin.computeGeneralizedGravity(model, data, q)
    limits = np.asarray(assembly.effort_limits, dtype=float)
    return pycapacity.force_polytope(J, limits, -limits, g).vertices.T


def assert_same_polytope(ours: np.ndarray, theirs: np.ndarray) -> None:
    """Every vertex of each within 1e-6 (relative) of the other's hull; equal volumes."""
    scale = np.abs(theirs).max()
    for a, b in ((ours, theirs), (theirs, ours)):
        hull = ConvexHull(b)
        outside = a @ hull.equations[:, :3].T + hull.equations[:, 3]
        assert outside.max() <= 1e-6 * scale
    assert ConvexHull(ours).volume == pytest.approx(ConvexHull(theirs).volume, rel=1e-6)


@pytest.mark.parametrize("name", ["panda_payload", "ur5_tool"])
def test_a_rigid_attachment_gives_pycapacitys_force_polytope(attached, name):
    """The extra forces resisted are minus the forces the arm can apply (pycapacity's
    polytope with gravity as its bias), at 10 configurations."""
    assembly = attached[name]
    for q in arm_configurations(assembly, 10, np.random.default_rng(3)):
        capacity = statics.wrench_capacity(assembly, q, model="rigid", object_mass=0.0)
        polytope = capacity.force_polytope()
        assert_same_polytope(polytope.vertices, -pycapacity_vertices(assembly, q))
        assert polytope.contains(polytope.vertices).all()
        assert not polytope.contains(2.0 * polytope.vertices).all()


def test_the_closed_form_polytope_equals_the_support_lps_hull(attached):
    """One rigid attachment: the halfspaces in closed form and the hull of support LPs
    (two methods) give one polytope; with a payload's weight too."""
    assembly = attached["panda_payload"]
    capacity = statics.wrench_capacity(assembly, assembly.q_grasp, model="rigid", object_mass=2.0)
    at = capacity.setup
    oracle = SliceOracle(at.design, at.oRw, at.loads.w_ext, SlicePart.FORCE)
    start = oracle.new_points(oracle.support(simplex_directions(3))[1])
    points = hull_search(oracle, start, tolerance=1e-9)
    assert_same_polytope(capacity.force_polytope().vertices, points)


def test_a_friction_model_on_an_attachment_is_refused(attached):
    assembly = attached["panda_payload"]
    with pytest.raises(statics.InvalidValueError, match="rigid"):
        statics.wrench_capacity(assembly, assembly.q_grasp)
    with pytest.raises(statics.InvalidValueError, match="rigid"):
        statics.torque_budget(assembly, assembly.q_grasp, model="soft")


def test_exact_cone_margins_lie_between_the_polygons(assemblies):
    assembly = assemblies["panda"]
    margins = {
        cone: statics.wrench_capacity(assembly, assembly.q_grasp, cone=cone)
        for cone in ("inner", "exact", "outer")
    }
    for part in ("force_margin", "torque_margin"):
        inner, exact, outer = (getattr(margins[c], part).value for c in ("inner", "exact", "outer"))
        assert getattr(margins["exact"], part).status is SearchStatus.CONVERGED
        assert inner <= exact * (1.0 + 1e-5) and exact <= outer * (1.0 + 1e-5)
    assert margins["inner"].force_margin.value < margins["outer"].force_margin.value


def test_bad_directions_are_refused(assemblies):
    assembly = assemblies["so101"]
    capacity = statics.wrench_capacity(assembly, assembly.q_grasp)
    for bad, error in (
        (np.zeros((1, 6)), statics.InvalidValueError),
        (np.ones((2, 3)), statics.ShapeError),
        (np.full((1, 6), np.nan), statics.NonFiniteError),
        ("up", statics.StaticsError),
    ):
        with pytest.raises(error):
            capacity.support(bad)


def test_the_document_is_json(assemblies):
    assembly = assemblies["so101"]
    document = statics.wrench_capacity(assembly, assembly.q_grasp).to_dict()
    text = json.dumps(document, allow_nan=False)
    assert json.loads(text)["schema"] == "grasp-statics.capacity/1"
    assert [a["direction"] for a in document["axes"]][:2] == ["+Fx", "-Fx"]


@pytest.mark.slow
def test_mujoco_holds_below_the_downward_extent_and_not_above(assemblies):
    """The largest extra downward force predicted, times 0.9, applied to the object in
    MuJoCo: held; times 1.2: it slips, drops, or a motor clamps at its limit."""
    pytest.importorskip("mujoco")
    assembly = assemblies["allegro"]
    q = assembly.q_grasp
    capacity = statics.wrench_capacity(assembly, q)
    g = assembly.model.gravity.linear
    down = np.r_[g / np.linalg.norm(g), np.zeros(3)]
    extent = capacity.support(down[None]).value[0]
    assert extent > 1.0
    outcomes = {}
    for factor in (0.9, 1.2):
        push = factor * extent * down
        budget = statics.torque_budget(assembly, q, task_wrench=push, objective="torque_aware")
        hold = statics.simulate_hold(assembly, budget, duration=1.0)
        outcomes[factor] = (budget.status, hold.status, hold.saturated_joints)
    assert outcomes[0.9][0] is statics.BudgetStatus.OK
    assert outcomes[0.9][1] is statics.HoldStatus.HELD, outcomes
    budget_status, status, saturated = outcomes[1.2]
    assert budget_status is not statics.BudgetStatus.OK
    assert status is not statics.HoldStatus.HELD or saturated, outcomes


def test_a_rigid_attachment_is_not_simulated(attached):
    pytest.importorskip("mujoco")
    assembly = attached["ur5_tool"]
    budget = statics.torque_budget(assembly, assembly.q_grasp, model="rigid")
    with pytest.raises(statics.InvalidValueError, match="rigid attachment"):
        statics.simulate_hold(assembly, budget)


def test_an_lp_piqp_calls_infeasible_is_decided(assemblies):
    """Two point contacts on the Panda's pads resist no torque about the line through
    them, and +Mx is 1.6e-7 rad off perpendicular to it: the extent's LP has one feasible
    y, 0, which PIQP calls infeasible; solve_lp asks HiGHS, which finds it."""
    assembly = assemblies["panda"]
    capacity = statics.wrench_capacity(assembly, assembly.q_grasp, model="point")
    at, d = capacity.setup, capacity.setup.design
    u = AXES[6]  # +Mx
    u_o = np.r_[at.oRw @ u[:3], at.oRw @ u[3:]]
    lps = capacity_lps(d, d.T[None], d.g[None], u_o[None], at.loads.w_ext[None])
    n = len(lps.c)
    free = np.full(n, np.inf)
    program = QuadraticProgram(
        np.zeros((n, n)), lps.c, lps.A[0], lps.b[0], lps.C[0], lps.d[0], -free, free
    )
    assert PiqpProblem(program).solve().status is SolverStatus.INFEASIBLE
    decided = solve_lp(program)
    assert decided.status is SolverStatus.OPTIMAL and abs(decided.x[-1]) <= 1e-9
    assert capacity.axes.status[6] is CapacityStatus.BOUNDED and capacity.axes.value[6] == 0.0


def test_the_sweeps_margins_are_the_wrench_capacitys(assemblies, rng):
    assembly = assemblies["so101"]
    Q = np.tile(assembly.q_grasp, (6, 1))
    Q[1:, :5] += rng.uniform(-0.2, 0.2, size=(5, 5))
    result = statics.sweep(assembly, Q, wrench_margin=True)
    plain = statics.sweep(assembly, Q)
    assert plain.force_margin is None and plain.torque_margin is None
    for i in range(len(Q)):
        capacity = statics.wrench_capacity(assembly, Q[i], result.held(i))
        assert result.force_margin[i] == pytest.approx(capacity.force_margin.value, rel=1e-7)
        assert result.torque_margin[i] == pytest.approx(capacity.torque_margin.value, rel=1e-7)


def test_the_sweep_command_writes_the_margins_and_colours_by_them(tmp_path):
    from statics.cli.main import main

    out, plot = tmp_path / "sweep.csv", tmp_path / "map.png"
    flags = ["--samples", "20", "--wrench-margin", "--no-progress"]
    code = main(["sweep", "--robot", "so101", *flags, "--out", str(out), "--plot", str(plot)])
    assert code == 0
    header = out.read_text().splitlines()[0].split(",")
    assert "force_margin_n" in header and "torque_margin_n_m" in header
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_sweep_of_an_attached_payload_equals_its_budgets(attached):
    """The sweep's object pose is the placement's up to round-off (1e-16 m off the
    contact): the torque scale must not be that offset (the QP would be singular)."""
    assembly = attached["panda_payload"]
    Q = np.tile(assembly.q_grasp, (3, 1))
    Q[1:, 0] += [0.1, 0.2]
    result = statics.sweep(assembly, Q, model="rigid")
    for i in range(len(Q)):
        budget = statics.torque_budget(assembly, Q[i], result.held(i), model="rigid")
        assert budget.status is statics.BudgetStatus.OK
        assert result[i].status is statics.BudgetStatus.OK
        assert result.capacity[i] == pytest.approx(budget.capacity.value, rel=1e-9)
