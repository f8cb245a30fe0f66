"""Verdicts that do not depend on the load's size: the same grasp at 1e-9 kg and at 1 kg
gives the same status, the same friction use, no pulling contact; an unloaded contact is
reported as unloaded at any friction coefficient."""

import numpy as np
import pytest

import statics

MASSES = (1e-9, 1e-6, 1e-3, 0.1)


@pytest.mark.parametrize("name", ["allegro", "ur5_allegro", "panda", "so101"])
def test_the_same_grasp_at_any_small_mass_has_the_same_verdict(assemblies, name):
    """The min-norm forces are homogeneous in the load (no squeeze): f(m) = m f(1 kg), so
    the friction use and the status are the same from 1e-9 kg to 0.1 kg."""
    asm = assemblies[name]
    held = asm.place_object(asm.q_grasp)
    budgets = [statics.torque_budget(asm, asm.q_grasp, held, object_mass=m) for m in MASSES]
    reference = budgets[-1]
    use = np.array([c.friction_utilisation for c in reference.contacts])
    for m, b in zip(MASSES, budgets):
        assert b.status is reference.status is statics.BudgetStatus.OK
        np.testing.assert_allclose(b.forces.forces / m, reference.forces.forces / 0.1, atol=1e-5)
        assert [c.unloaded for c in b.contacts] == [c.unloaded for c in reference.contacts]
        np.testing.assert_allclose([c.friction_utilisation for c in b.contacts], use, atol=1e-6)
        assert_physical(b, m)


def assert_physical(b, scale):
    """No contact pulls, none uses more friction than the safety factor leaves."""
    normal = np.array([c.normal_force for c in b.contacts])
    assert normal.min() >= -1e-9 * scale
    uses = np.array([c.friction_utilisation for c in b.contacts])
    assert np.isfinite(uses).all() and uses.max() <= 1.0 / b.options.safety_factor + 1e-6


@pytest.mark.parametrize("name", ["allegro", "ur5_allegro", "panda", "so101"])
@pytest.mark.parametrize("objective", ["torque_aware", "max_margin"])
def test_the_other_objectives_decide_at_any_small_mass(assemblies, name, objective):
    """These forces are not homogeneous (a squeeze may lower the joints' gravity load, the
    max-margin forces push up to their bound), but they are forces a grasp can hold with."""
    asm = assemblies[name]
    held = asm.place_object(asm.q_grasp)
    for m in MASSES:
        b = statics.torque_budget(asm, asm.q_grasp, held, object_mass=m, objective=objective)
        assert b.status is statics.BudgetStatus.OK
        assert_physical(b, max(m, 1e-3))


@pytest.mark.parametrize("mass", [1e3, 1e6])
def test_at_huge_masses_the_verdict_is_a_verdict(assemblies, mass):
    asm = assemblies["ur5_allegro"]
    b = statics.torque_budget(asm, asm.q_grasp, object_mass=mass)
    assert b.status is statics.BudgetStatus.OVER_LIMIT  # the joints, not a solver failure
    uses = np.array([c.friction_utilisation for c in b.contacts])
    one = statics.torque_budget(asm, asm.q_grasp, object_mass=1.0)
    np.testing.assert_allclose(uses, [c.friction_utilisation for c in one.contacts], atol=1e-6)


@pytest.mark.parametrize("mu", [1e-6, 0.5, 1e3])
def test_an_unloaded_contact_is_unloaded_at_any_mu(assemblies, mu):
    """The default grasp of the Allegro hand leaves the middle finger without load."""
    asm = assemblies["allegro"]
    b = statics.torque_budget(asm, asm.q_grasp, mu=mu, object_mass=1e-3)
    uses = np.array([c.friction_utilisation for c in b.contacts])
    assert np.isfinite(uses).all()
    for c in b.contacts:
        if c.unloaded:
            assert c.friction_utilisation == 0.0 and c.normal_force <= 1e-6 * max(
                d.normal_force for d in b.contacts
            )
    if mu == 0.5:
        assert [c.unloaded for c in b.contacts] == [False, True, False, False]


def test_the_sweep_reports_the_same_friction_use_at_tiny_loads(assemblies):
    asm = assemblies["ur5_allegro"]
    Q = np.tile(asm.q_grasp, (3, 1))
    tiny, unit = (statics.sweep(asm, Q, object_mass=m) for m in (1e-9, 0.1))
    np.testing.assert_allclose(tiny.friction_utilisation, unit.friction_utilisation, atol=1e-6)
    np.testing.assert_array_equal(tiny.status, unit.status)
