"""Torque budget on real robots: rnea cross-checks, equilibrium, capacity, torque-aware forces."""

import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import statics
from statics.cli.main import main
from statics.manipulator.budget import BudgetStatus, CapacityStatus, torque_budget

ROBOTS = ["panda", "ur5_allegro", "allegro"]


def rnea_torques(model, q, held, contact_forces, basis):
    """Torques from Pinocchio's rnea with the reactions -F_i applied on the finger links."""
    data = model.createData()
    fext = pin.StdVec_Force()
    for _ in range(model.njoints):
        fext.append(pin.Force.Zero())
    for c, f in zip(held.contacts, contact_forces):
        frame = model.frames[c.frame_id]
        F_c = pin.Force(-(basis @ f))
        fext[frame.parentJoint] += frame.placement.act(c.fMc.act(F_c))
    return pin.rnea(model, data, q, np.zeros(model.nv), np.zeros(model.nv), fext)


@pytest.mark.parametrize("name", ROBOTS)
def test_budget_torques_equal_rnea_and_gravity(assemblies, name):
    asm = assemblies[name]
    b = torque_budget(asm, asm.q_grasp, object_mass=0.3)
    held = asm.place_object(asm.q_grasp)
    basis = statics.ContactModel.SOFT_FINGER.basis
    forces = [c.force for c in b.contacts]
    np.testing.assert_allclose(
        b.tau, rnea_torques(asm.model, asm.q_grasp, held, forces, basis), atol=1e-9
    )
    data = asm.model.createData()
    zero = np.zeros(asm.model.nv)
    np.testing.assert_allclose(
        b.tau_gravity, pin.rnea(asm.model, data, asm.q_grasp, zero, zero), atol=1e-10
    )
    np.testing.assert_allclose(b.tau, b.tau_gravity + b.tau_grasp, atol=1e-12)
    assert b.tau.shape == b.limits.shape == b.utilisation.shape == (asm.model.nv,)
    assert len(b.joint_names) == asm.model.nv


@pytest.mark.parametrize("name", ROBOTS)
def test_contact_wrenches_balance_the_weight_in_the_world(assemblies, name):
    """sum_i wMc_i . (B f_i) + weight = 0, about the world origin."""
    asm = assemblies[name]
    mass = 0.3
    b = torque_budget(asm, asm.q_grasp, object_mass=mass)
    basis = statics.ContactModel.SOFT_FINGER.basis
    total = sum(c.wMc.act(pin.Force(basis @ c.force)).vector for c in b.contacts)
    weight = pin.Force(mass * asm.model.gravity.linear, np.zeros(3))
    weight_w = pin.SE3(np.eye(3), b.held.wMo.translation).act(weight).vector
    np.testing.assert_allclose(total + weight_w, 0.0, atol=1e-8)
    assert b.status is BudgetStatus.OK
    assert b.forces.status is statics.ForceStatus.OPTIMAL


@pytest.mark.parametrize("name", ["ur5_allegro", "panda", "allegro"])
def test_capacity_is_where_the_binding_limit_is_reached(assemblies, name):
    asm = assemblies[name]
    cap = torque_budget(asm, asm.q_grasp).capacity
    assert cap.status is CapacityStatus.BOUNDED and cap.value > 0.3
    assert cap.binding_joints or cap.binding_contacts
    at = torque_budget(asm, asm.q_grasp, object_mass=cap.value, objective="torque_aware")
    assert at.status is BudgetStatus.OK
    if cap.binding_joints:
        assert np.max(at.utilisation) == pytest.approx(1.0, abs=1e-5)
        binding = at.joint_names.index(cap.binding_joints[0])
        assert at.utilisation[binding] == pytest.approx(1.0, abs=1e-5)
    over = torque_budget(asm, asm.q_grasp, object_mass=1.01 * cap.value, objective="torque_aware")
    assert over.status in (BudgetStatus.OVER_LIMIT, BudgetStatus.SLIPS)


@pytest.mark.parametrize("name", ROBOTS)
def test_torque_aware_never_worse_than_min_norm(assemblies, name):
    asm = assemblies[name]
    for mass in (0.1, 0.3, 0.6):
        plain = torque_budget(asm, asm.q_grasp, object_mass=mass)
        aware = torque_budget(asm, asm.q_grasp, object_mass=mass, objective="torque_aware")
        assert np.max(aware.utilisation) <= np.max(plain.utilisation) + 1e-7
        assert aware.forces.residual < 1e-7
        assert aware.forces.objective is statics.BudgetObjective.TORQUE_AWARE
        assert aware.options.objective is statics.BudgetObjective.TORQUE_AWARE


def test_torque_aware_holds_what_min_norm_cannot(assemblies):
    """Weak index-finger motors: min-norm forces overload them, torque-aware ones
    shift the load to the other fingers."""
    asm = assemblies["allegro"]
    names = torque_budget(asm, asm.q_grasp).joint_names
    weak = np.array(asm.effort_limits)
    for joint in ("joint_0.0", "joint_1.0", "joint_2.0"):
        weak[names.index(joint)] = 0.01
    plain = torque_budget(asm, asm.q_grasp, object_mass=0.3, effort_limits=weak)
    aware = torque_budget(
        asm, asm.q_grasp, object_mass=0.3, effort_limits=weak, objective="torque_aware"
    )
    assert plain.status is BudgetStatus.OVER_LIMIT
    assert plain.most_loaded_joint in ("joint_0.0", "joint_1.0", "joint_2.0")
    assert aware.status is BudgetStatus.OK
    assert np.max(aware.utilisation) < np.max(plain.utilisation) - 0.5
    assert np.abs(aware.forces.residual_wrench).max() < 1e-7
    assert aware.forces.polyhedral_margins.min() > -1e-7


def test_elliptic_budget_stays_in_the_coupled_cone(assemblies):
    asm = assemblies["allegro"]
    soft = torque_budget(asm, asm.q_grasp, model="soft", safety_factor=1.0)
    elliptic = torque_budget(asm, asm.q_grasp, model="soft_elliptic", safety_factor=1.0)
    assert elliptic and elliptic.forces.residual < 1e-6
    uses = [c.friction_utilisation for c in elliptic.contacts]
    coupled = statics.friction_utilisation(
        np.array([c.force for c in elliptic.contacts]), "soft_elliptic", 0.5, 0.005
    )
    np.testing.assert_allclose(uses, coupled, atol=1e-12)
    assert max(uses) <= 1.0 + 1e-6
    # The product cone's min-norm forces use full friction and full torsion at once: outside
    # the coupled cone (the 141 %).
    soft_forces = np.array([c.force for c in soft.contacts])
    assert max(statics.friction_utilisation(soft_forces, "soft_elliptic", 0.5, 0.005)) > 1.3


def test_heavy_object_is_over_limit_and_names_the_joint(assemblies):
    asm = assemblies["ur5_allegro"]
    b = torque_budget(asm, asm.q_grasp, object_mass=1000.0)
    assert b.status is BudgetStatus.OVER_LIMIT and not b
    assert b.most_loaded_joint in b.joint_names
    assert b.margin < 0


def test_frictionless_fingers_on_a_sphere_slip(assemblies):
    """Frictionless normals all pass through the sphere's centre: no torque, and a
    four-contact frictionless grasp cannot hold a weight with a moment about the centre."""
    asm = assemblies["allegro"]
    b = torque_budget(
        asm, asm.q_grasp, model="frictionless", object_mass=0.3, task_wrench=[0, 0, 0, 0.01, 0, 0]
    )
    assert b.status is BudgetStatus.SLIPS and not b
    np.testing.assert_allclose(b.forces.residual_wrench[3:], b.w_ext[3:], atol=1e-6)


def test_task_wrench_and_its_capacity(assemblies):
    asm = assemblies["ur5_allegro"]
    push = np.array([0.0, 0.0, -1.0, 0.0, 0.0, 0.0])  # 1 N down on top of the weight
    heavier = torque_budget(asm, asm.q_grasp, object_mass=0.3, task_wrench=push)
    same = torque_budget(asm, asm.q_grasp, object_mass=0.3 + 1.0 / 9.81)
    np.testing.assert_allclose(heavier.w_ext, same.w_ext, atol=1e-12)
    np.testing.assert_allclose(heavier.tau, same.tau, atol=1e-7)
    scale = torque_budget(asm, asm.q_grasp, object_mass=0.3, capacity_direction=push).capacity
    assert scale.quantity == "task_wrench_scale"
    # Pushing down by s N is the same as adding s / g kg to the 0.3 kg held.
    g = np.linalg.norm(asm.model.gravity.linear)
    assert scale.value == pytest.approx((same.capacity.value - 0.3) * g, rel=1e-6)
    assert scale.binding_joints == same.capacity.binding_joints


def test_effort_limit_override_changes_the_budget(assemblies):
    asm = assemblies["allegro"]
    weak = np.full(asm.model.nv, 0.05)
    b = torque_budget(asm, asm.q_grasp, object_mass=0.3, effort_limits=weak)
    assert b.limits_source == ("user override",) * asm.model.nv
    assert b.status is BudgetStatus.OVER_LIMIT
    stronger = asm.with_effort_limits(np.full(asm.model.nv, 5.0))
    assert torque_budget(stronger, stronger.q_grasp).capacity.value > 5.0


def test_bad_budget_input(assemblies):
    asm = assemblies["allegro"]
    with pytest.raises(statics.ShapeError):
        torque_budget(asm, np.zeros(3))
    with pytest.raises(statics.InvalidValueError, match="mass"):
        torque_budget(asm, asm.q_grasp, object_mass=-1.0)
    with pytest.raises(statics.InvalidValueError, match="effort_limits"):
        torque_budget(asm, asm.q_grasp, effort_limits=np.zeros(asm.model.nv))
    with pytest.raises(statics.ShapeError):
        torque_budget(asm, asm.q_grasp, task_wrench=[1.0, 2.0])


def test_cli_default_run_holds_and_prints_the_table(capsys, tmp_path):
    out_json = tmp_path / "budget.json"
    assert main(["budget", "--json", str(out_json)]) == 0
    text = capsys.readouterr().out
    assert "Status: OK" in text and "joint_14.0" in text and "Capacity:" in text
    assert "link_15.0_tip" in text
    data = json.loads(out_json.read_text())
    assert data["status"] == "OK" and len(data["joints"]) == 22 and len(data["contacts"]) == 4


def test_cli_heavy_mass_exits_1_naming_the_binding_joint(capsys):
    assert main(["budget", "--mass", "1000"]) == 1
    text = capsys.readouterr().out
    assert "OVER_LIMIT" in text
    assert "bound by joint joint_14.0" in text


def test_cli_bad_arguments_exit_2(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["budget", "--bogus"])
    assert exit_.value.code == 2
    assert main(["budget", "--robot", "pnda"]) == 2
    assert "did you mean 'panda'" in capsys.readouterr().err
    assert main(["budget", "--mass", "-2"]) == 2


def test_finger_contacts_are_validated_when_built():
    bad = pin.SE3.Identity()
    bad.rotation = np.diag([1.0, 1.0, -1.0])
    with pytest.raises(statics.InvalidRotationError):
        statics.FingerContact("link", 3, bad, "tip")
    with pytest.raises(statics.InvalidValueError, match="frame_id"):
        statics.FingerContact("link", 2.5, pin.SE3.Identity(), "tip")


def test_a_contact_on_a_frame_the_model_lacks_is_refused(assemblies):
    asm = assemblies["allegro"]
    held = asm.place_object(asm.q_grasp)
    wrong = statics.HeldObject(
        held.wMo, (statics.FingerContact("nowhere", 10_000, pin.SE3.Identity(), "x"),)
    )
    with pytest.raises(statics.InvalidValueError, match="frame_id"):
        torque_budget(asm, asm.q_grasp, wrong)


# --- safety factor, minimum normal force, objectives -------------------------------------------

#: Budgets computed before the safety factor existed (min-norm, torque-aware; mu 0.5, gamma
#: 0.005 m, 0.3 kg, inner 8-edge cones): S = 1 must reproduce them.
BEFORE = json.loads((Path(__file__).parent / "data" / "budget_s1.json").read_text())


@pytest.mark.parametrize("name", ROBOTS)
def test_safety_factor_one_gives_the_textbook_budget(assemblies, name):
    asm = assemblies[name]
    before = BEFORE[f"{name}/min_norm"]
    b = torque_budget(asm, asm.q_grasp, safety_factor=1.0)
    np.testing.assert_allclose(b.forces.forces, before["forces"], atol=1e-7)
    np.testing.assert_allclose(b.tau, before["tau"], atol=1e-7)
    assert b.capacity.value == pytest.approx(before["capacity"], rel=1e-7)
    np.testing.assert_allclose(
        [c.friction_utilisation for c in b.contacts], before["friction_utilisation"], atol=1e-6
    )
    aware = torque_budget(asm, asm.q_grasp, safety_factor=1.0, objective="torque_aware")
    before_aware = BEFORE[f"{name}/torque_aware"]
    u_before = np.max(np.abs(before_aware["tau"]) / aware.limits)
    assert np.max(aware.utilisation) == pytest.approx(u_before, abs=1e-6)


@pytest.mark.parametrize("name", ROBOTS)
def test_safety_factor_two_halves_the_friction_use_and_shrinks_the_capacity(assemblies, name):
    asm = assemblies[name]
    textbook = torque_budget(asm, asm.q_grasp, safety_factor=1.0)
    for objective in ("min_norm", "torque_aware", "max_margin"):
        b = torque_budget(asm, asm.q_grasp, objective=objective)  # S = 2 by default
        assert b.options.safety_factor == 2.0 and b.status is BudgetStatus.OK
        uses = np.array([c.friction_utilisation for c in b.contacts])
        assert uses.max() <= 0.5 + 1e-6
        # Against the true mu, directly from the forces.
        forces = np.array([c.force for c in b.contacts])
        # (to 1e-9: the model function reads friction loads under 1e-9 N as none)
        np.testing.assert_allclose(
            uses, statics.friction_utilisation(forces, "soft", 0.5, 0.005), atol=1e-9
        )
        assert b.capacity.value < textbook.capacity.value - 1e-3
    # The min-norm forces sit on the mu/2 boundary: the same check at S = 1 fails.
    assert max(c.friction_utilisation for c in textbook.contacts) > 0.99


def test_a_minimum_normal_force_squeezes_every_contact(assemblies):
    asm = assemblies["allegro"]
    plain = torque_budget(asm, asm.q_grasp)
    squeezed = torque_budget(asm, asm.q_grasp, min_normal_force=1.0)
    normals = [c.normal_force for c in squeezed.contacts]
    assert min(c.normal_force for c in plain.contacts) < 1e-6  # an unloaded finger at f_min = 0
    assert min(normals) >= 1.0 - 1e-6 and squeezed.forces.residual < 1e-7
    assert squeezed.capacity.value < plain.capacity.value
    np.testing.assert_allclose(
        squeezed.tau,
        rnea_torques(
            asm.model,
            asm.q_grasp,
            squeezed.held,
            [c.force for c in squeezed.contacts],
            statics.ContactModel.SOFT_FINGER.basis,
        ),
        atol=1e-9,
    )


def smallest_slack(b, S=2.0):
    """Smallest normal-force slack of the budget's forces in the design cones (mu/S, gamma/S)."""
    cones = b.forces.grasp.cones(b.forces.edges, b.forces.approximation)
    return min(float(cone.margin(c.force)) for cone, c in zip(cones, b.contacts))


@pytest.mark.parametrize("name", ROBOTS)
def test_max_margin_forces_are_farthest_inside_the_cones_within_the_limits(assemblies, name):
    asm = assemblies[name]
    best = torque_budget(asm, asm.q_grasp, objective="max_margin")
    assert best.status is BudgetStatus.OK and not best.same_as_min_norm
    assert best.forces.objective is statics.BudgetObjective.MAX_MARGIN
    assert np.abs(best.forces.residual_wrench).max() < 1e-7  # equilibrium
    assert np.max(best.utilisation) <= 1.0 + 1e-6  # within every limit
    slack = smallest_slack(best)
    assert slack == pytest.approx(best.forces.margin, abs=1e-6)
    for objective in ("min_norm", "torque_aware"):
        other = torque_budget(asm, asm.q_grasp, objective=objective)
        assert slack >= smallest_slack(other) - 1e-7
    assert slack > 0.1  # strictly inside, unlike the min-norm forces


def test_max_margin_over_the_limits_stays_within_the_smallest_scaled_limits(assemblies):
    asm = assemblies["allegro"]
    weak = np.full(asm.model.nv, 0.05)
    b = torque_budget(asm, asm.q_grasp, objective="max_margin", effort_limits=weak)
    aware = torque_budget(asm, asm.q_grasp, objective="torque_aware", effort_limits=weak)
    assert b.status is aware.status is BudgetStatus.OVER_LIMIT
    assert np.max(b.utilisation) == pytest.approx(np.max(aware.utilisation), abs=1e-5)
    assert b.forces.residual < 1e-7


@pytest.mark.parametrize("name", ROBOTS)
def test_torque_aware_forces_are_the_min_norm_ones_among_the_best(assemblies, name):
    """A second solver (HiGHS for the LP, Clarabel through cvxpy for the QP) finds the same
    unique answer: the least largest utilisation, then the least norm."""
    cp = pytest.importorskip("cvxpy")
    from scipy.optimize import linprog

    asm = assemblies[name]
    b = torque_budget(asm, asm.q_grasp, objective="torque_aware")
    grasp = b.forces.grasp
    G, H = grasp.grasp_map(), grasp.face_matrix(b.forces.edges, b.forces.approximation)
    data = asm.model.createData()
    held = b.held
    Tmap = statics.torque_map(
        asm.model,
        data,
        b.q,
        [c.frame_id for c in held.contacts],
        [c.fMc for c in held.contacts],
        [statics.ContactModel.SOFT_FINGER.basis] * len(held.contacts),
    )
    g, lim, m = b.tau_gravity, b.limits, G.shape[1]
    # LP: min y, |g + T f| <= y lim.
    A_ub = np.block([[H, np.zeros((len(H), 1))], [Tmap, -lim[:, None]], [-Tmap, -lim[:, None]]])
    b_ub = np.r_[np.zeros(len(H)), -g, g]
    lp = linprog(
        np.r_[np.zeros(m), 1.0],
        A_ub=A_ub,
        b_ub=b_ub,
        A_eq=np.hstack([G, np.zeros((6, 1))]),
        b_eq=-b.w_ext,
        bounds=[(None, None)] * m + [(0, None)],
        method="highs",
    )
    u_star = lp.x[-1]
    assert np.max(b.utilisation) == pytest.approx(u_star, abs=1e-6)
    f = cp.Variable(m)
    bound = (u_star + 1e-7) * lim
    qp = cp.Problem(
        cp.Minimize(cp.sum_squares(f)),
        [G @ f == -b.w_ext, H @ f <= 0, g + Tmap @ f <= bound, g + Tmap @ f >= -bound],
    )
    qp.solve(solver=cp.CLARABEL, tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12)
    np.testing.assert_allclose(b.forces.forces, f.value, atol=1e-5)


def test_the_report_says_when_an_objective_gave_the_min_norm_forces(assemblies):
    from statics.cli.report import format_budget

    panda, allegro = assemblies["panda"], assemblies["allegro"]
    same = torque_budget(panda, panda.q_grasp, objective="torque_aware")
    plain = torque_budget(panda, panda.q_grasp)
    assert same.same_as_min_norm and plain.same_as_min_norm
    np.testing.assert_allclose(same.forces.forces, plain.forces.forces, atol=1e-5)
    assert "Forces: torque-aware (the same forces as min-norm)" in format_budget(same)
    # On the hand the thumb's joint_14.0 binds: the torque-aware forces move load off it.
    other = torque_budget(allegro, allegro.q_grasp, objective="torque_aware")
    first = torque_budget(allegro, allegro.q_grasp)
    assert not other.same_as_min_norm
    assert np.max(np.abs(other.forces.forces - first.forces.forces)) > 1e-3
    assert "Forces: torque-aware, in the cones" in format_budget(other)
    assert "same forces" not in format_budget(first)


def test_bad_safety_factor_objective_and_squeeze(assemblies):
    asm = assemblies["allegro"]
    for bad in (0.5, float("nan"), float("inf")):
        with pytest.raises(statics.InvalidValueError, match="safety_factor"):
            torque_budget(asm, asm.q_grasp, safety_factor=bad)
    for bad in (-1.0, float("nan"), float("inf")):
        with pytest.raises(statics.InvalidValueError, match="min_normal_force"):
            torque_budget(asm, asm.q_grasp, min_normal_force=bad)
    with pytest.raises(statics.UnknownNameError, match="budget objective 'max_payload'"):
        torque_budget(asm, asm.q_grasp, objective="max_payload")
    with pytest.warns(DeprecationWarning, match="objective='torque_aware'"):
        with pytest.raises(statics.InvalidValueError, match="torque_aware"):
            torque_budget(asm, asm.q_grasp, objective="max_margin", torque_aware=True)
    with pytest.warns(DeprecationWarning, match="torque_aware= is deprecated"):
        aware = torque_budget(asm, asm.q_grasp, torque_aware=True)
    assert aware.options.objective is statics.BudgetObjective.TORQUE_AWARE


def test_cli_safety_factor_objective_and_squeeze(capsys):
    assert (
        main(
            [
                "budget",
                "--safety-factor",
                "1",
                "--objective",
                "max_margin",
                "--min-normal-force",
                "0.5",
            ]
        )
        == 0
    )
    text = capsys.readouterr().out
    assert "Forces: max-margin, in the cones of mu/S and gamma/S, safety factor S = 1" in text
    assert "every normal force >= 0.5 N" in text
    assert main(["budget", "--safety-factor", "0.5"]) == 2
    assert "--safety-factor=0.5" in capsys.readouterr().err
