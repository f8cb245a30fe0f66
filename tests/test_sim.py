"""MuJoCo physics check of torque budgets: margin forces hold, boundary forces slip, clamps drop."""

import dataclasses
import sys

import numpy as np
import pinocchio as pin
import pytest

import statics
from statics.cli.main import main
from statics.manipulator.budget import BudgetStatus, torque_budget
from statics.sim import HoldStatus, simulate_hold
from statics.sim.mujoco_model import balanced_inertia

ROBOTS = ["allegro", "ur5_allegro", "panda"]
#: The physical friction, the budget's defaults.
MU, GAMMA = 0.5, 0.005


def margin_budget(asm):
    """The default budget: forces in the cones of mu / 2 and gamma / 2 (safety factor S = 2)."""
    budget = torque_budget(asm, asm.q_grasp)
    options = budget.options
    assert options.safety_factor == 2.0 and (options.mu, options.gamma) == (MU, GAMMA)
    return budget


@pytest.mark.sim
@pytest.mark.parametrize("name", ROBOTS)
def test_margin_forces_hold_the_object_for_two_seconds(assemblies, name):
    asm = assemblies[name]
    budget = margin_budget(asm)
    assert budget.status is BudgetStatus.OK
    result = simulate_hold(asm, budget, duration=2.0)  # the true mu and gamma, by default
    assert result.status is HoldStatus.HELD and result
    assert result.simulated_time == pytest.approx(2.0, abs=1e-6)
    assert result.max_translation_drift < result.translation_threshold == 2e-3
    assert result.max_rotation_drift < result.rotation_threshold
    assert result.saturated_joints == ()
    assert result.feedback_ratio < 0.05  # the feedforward does the holding
    # MuJoCo's equilibrium normal forces are the budget's, to a few percent.
    np.testing.assert_allclose(
        result.normal_forces, result.budget_normal_forces, rtol=0.05, atol=0.02
    )
    assert result.other_normal_force == pytest.approx(0.0, abs=1e-9)
    assert (result.mu, result.gamma, result.condim) == (MU, GAMMA, 4)


@pytest.mark.sim
def test_forces_on_the_friction_boundary_drop_the_sphere(assemblies):
    asm = assemblies["allegro"]
    budget = torque_budget(asm, asm.q_grasp, safety_factor=1.0)  # the textbook forces
    assert budget.status is BudgetStatus.OK
    assert max(c.friction_utilisation for c in budget.contacts) == pytest.approx(1.0, abs=1e-6)
    result = simulate_hold(asm, budget, mu=MU, gamma=GAMMA)
    assert result.status is HoldStatus.DROPPED and not result
    assert result.simulated_time < 1.0  # the run stops once the object is out of the hand
    np.testing.assert_allclose(result.normal_forces, 0.0)


@pytest.mark.sim
def test_over_limit_budget_drops_once_the_actuators_clamp(assemblies):
    asm = assemblies["allegro"]
    weak = asm.with_effort_limits(np.full(asm.model.nv, 0.05))
    budget = margin_budget(weak)
    assert budget.status is BudgetStatus.OVER_LIMIT
    result = simulate_hold(weak, budget, mu=MU, gamma=GAMMA)
    assert result.status is HoldStatus.DROPPED
    over = {n for n, u in zip(budget.joint_names, budget.utilisation) if u > 1.0}
    assert set(result.saturated_joints) & over


@pytest.mark.sim
def test_a_tight_threshold_turns_a_hold_into_a_slip(assemblies):
    asm = assemblies["panda"]
    result = simulate_hold(asm, margin_budget(asm), duration=0.5, translation_threshold=1e-6)
    assert result.status is HoldStatus.SLIPPED
    assert 1e-6 < result.max_translation_drift < 2e-3


@pytest.mark.sim
def test_the_object_can_be_given_as_a_rigid_object(assemblies):
    asm = assemblies["allegro"]
    budget = margin_budget(asm)
    sphere = statics.RigidObject.sphere(budget.held.shape.radius, wMs=budget.held.wMo)
    result = simulate_hold(asm, budget, duration=0.5, obj=sphere, mu=MU, gamma=GAMMA)
    assert result.status is HoldStatus.HELD


def test_balanced_inertia_meets_the_triangle_inequality():
    R = pin.exp3(np.array([0.3, -0.2, 0.5]))
    bad = R @ np.diag([1e-6, 1e-6, 5e-6]) @ R.T
    fixed = balanced_inertia(bad)
    np.testing.assert_allclose(np.linalg.eigvalsh(fixed), np.full(3, 7e-6 / 3), rtol=1e-9)
    good = R @ np.diag([1e-6, 2e-6, 2.5e-6]) @ R.T
    np.testing.assert_allclose(balanced_inertia(good), good, atol=1e-18)


@pytest.mark.sim
def test_bad_simulation_input(assemblies):
    asm = assemblies["panda"]
    budget = margin_budget(asm)
    with pytest.raises(statics.InvalidValueError, match="duration"):
        simulate_hold(asm, budget, duration=0.0)
    with pytest.raises(statics.InvalidValueError, match="kd"):
        simulate_hold(asm, budget, kd=-1.0)
    held = statics.HeldObject(budget.held.wMo, budget.held.contacts)  # no shape
    no_shape = dataclasses.replace(budget, held=held)
    with pytest.raises(statics.InvalidValueError, match="obj"):
        simulate_hold(asm, no_shape)
    other = margin_budget(assemblies["allegro"])
    for robot, budget_, match in (
        (None, budget, "robot"),
        ("panda", budget, "robot"),
        (asm, None, "budget"),
        (asm, other, "robot"),  # a budget of another robot
    ):
        with pytest.raises(statics.InvalidValueError, match=match):
            simulate_hold(robot, budget_)
    for bad in ("0.2", True, None, float("nan"), -1.0):
        with pytest.raises(statics.InvalidValueError, match="duration"):
            simulate_hold(asm, budget, duration=bad)
    for key, bad in (("kd", "soft"), ("kp", None), ("mu", "0.5"), ("gamma", True)):
        with pytest.raises(statics.InvalidValueError, match=key):
            simulate_hold(asm, budget, **{key: bad})
    with pytest.raises(statics.InvalidValueError, match="obj"):
        simulate_hold(asm, budget, obj="sphere:0.03")


def test_without_mujoco_the_error_names_the_extra(assemblies, monkeypatch):
    asm = assemblies["panda"]
    budget = margin_budget(asm)
    monkeypatch.setitem(sys.modules, "mujoco", None)  # what an absent package looks like
    with pytest.raises(statics.MissingDependencyError, match=r"grasp-statics\[sim\]") as error:
        statics.simulate_hold(asm, budget)
    assert isinstance(error.value, ImportError)


@pytest.mark.sim
@pytest.mark.parametrize(
    ("robot", "options", "verdict", "status"),
    [
        ("allegro", [], "HELD", 0),  # S = 2: simulated with the true mu, not mu / 2
        ("allegro", ["--safety-factor", "1"], "DROPPED", 1),  # forces on the friction boundary
    ],
)
def test_cli_simulate_prints_the_verdict_and_exits_1_on_a_drop(
    capsys, robot, options, verdict, status
):
    assert main(["budget", "--robot", robot, "--simulate", *options]) == status
    out = capsys.readouterr().out
    assert f"mu = 0.5, gamma = 0.005 m, condim 4): {verdict}" in out
    assert "largest drift of the object in the palm frame" in out
