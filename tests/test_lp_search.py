"""LPs that decide: the issue's reproductions, and a small sample of the search of
``benchmarks/lp_search.py`` (no SOLVER_FAILED, every sweep row equal to its budget)."""

import numpy as np
import pytest

import statics
from benchmarks import lp_search

SO101_Q = [0.7842075028594029, 0.639920963112953, 1.0053009646069682, 0.07091568941640869]


def test_a_capacity_the_sweep_finds_the_budget_finds_too(assemblies):
    a = assemblies["so101"]
    q = np.array([-SO101_Q[0], *SO101_Q[1:], 0.7868082339979732, 0.3])
    r = statics.sweep(a, np.array([a.q_grasp, q]), object_mass=0.3)
    b = statics.torque_budget(a, q, r.held(1), r.options)
    assert b.capacity.status is statics.CapacityStatus.BOUNDED
    assert b.capacity.value == pytest.approx(r.capacity[1], abs=1e-9)
    assert b.capacity.value == pytest.approx(1.5897, abs=1e-4)  # the plain LP's answer


@pytest.mark.parametrize("objective", ["torque_aware", "max_margin"])
def test_at_a_vertex_change_the_lps_decide(assemblies, objective):
    a = assemblies["so101"]
    b = statics.torque_budget(a, a.q_grasp, object_mass=2.347061724309426, objective=objective)
    assert b.status is statics.BudgetStatus.OVER_LIMIT
    assert np.max(b.utilisation) == pytest.approx(1.49991, abs=1e-5)  # a plain LP's


@pytest.mark.parametrize("mass", [3.5676520312864417, None])
def test_exactly_at_the_capacity_the_max_margin_lp_decides(assemblies, mass):
    """The feasible set is one point there (None: at this library's own capacity)."""
    a = assemblies["panda"]
    mass = statics.torque_budget(a, a.q_grasp).capacity.value if mass is None else mass
    b = statics.torque_budget(a, a.q_grasp, object_mass=mass, objective="max_margin")
    assert b.status is not statics.BudgetStatus.SOLVER_FAILED
    assert b.forces.residual < 1e-6


@pytest.mark.parametrize("name", ["so101", "panda", "allegro"])
def test_a_sample_of_the_search_finds_nothing(name):
    report = lp_search.search(name, 12, seed=3)
    assert report["solver_failed"] == 0 and report["disagreements"] == 0
    assert report["budgets"] > 12 * 4  # masses swept through the capacity
