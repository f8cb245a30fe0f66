"""The polyhedral bracket of an exact-cone budget: the inner and outer polygons' answers.

With ``cone="exact"`` the budget's forces and capacity come from second-order cones.
The same steps with the inner polyhedral cones (edges on the exact cone, so inside it)
and the outer ones (faces tangent to it, so around it) bound every answer
(Murray, Li and Sastry 1994, sec. 5.2 for the cones): the capacity, a largest load,
``inner <= exact <= outer``; the objective's value, for min-norm forces the least
``||f||`` [N] and for torque-aware ones the least largest utilisation (both minima:
``outer <= exact <= inner``), for max-margin forces the largest normal-force slack
[N] (a maximum: ``inner <= exact <= outer``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from statics.manipulator.budget.capacity import capacity_at
from statics.manipulator.budget.objectives import Forces, forces
from statics.manipulator.budget.options import BudgetObjective, BudgetOptions
from statics.manipulator.budget.result import Bracket
from statics.manipulator.budget.steps import Design, Loads
from statics.model.cones import ConeApproximation
from statics.model.grasp import Grasp


def objective_value(found: Forces, d: Design, objective: BudgetObjective) -> float:
    """What the objective optimises: ``||f||`` [N] (min-norm), the largest utilisation
    ``max |g + T f| / limit`` (torque-aware) or the smallest normal-force slack [N]
    (max-margin)."""
    f = found.chosen.forces
    if objective is BudgetObjective.MIN_NORM:
        return float(np.linalg.norm(f))
    if objective is BudgetObjective.TORQUE_AWARE:
        return float(np.max(np.abs(d.g + d.T @ f) / d.limits))
    return float(found.chosen.margin)


def bracket(
    grasp: Grasp,
    options: BudgetOptions,
    exact: tuple[Forces, Design],
    loads: Loads,
    oRw: np.ndarray,
    joint_names: Sequence[str],
) -> Bracket | None:
    """The budget's steps with the inner and the outer polygons, beside the exact answer
    ``exact`` (its forces and design); None when the options' cones are polygons."""
    if options.cone.polyhedral:
        return None
    found: list[tuple[float, float]] = []
    for cone in (ConeApproximation.INNER, ConeApproximation.OUTER):
        polygons = options.replace(cone=cone)
        faces = grasp.face_matrix(options.edges, cone)
        d = dataclasses.replace(exact[1], H=faces, cones=())  # same grasp, passive forces
        value = objective_value(forces(grasp, d, loads.w_ext, polygons), d, options.objective)
        capacity = capacity_at(grasp, d, polygons, loads, oRw, joint_names).value
        found.append((capacity, value))
    (inner_c, inner_v), (outer_c, outer_v) = found
    exact_value = objective_value(exact[0], exact[1], options.objective)
    return Bracket((inner_c, outer_c), (inner_v, outer_v), exact_value, options.edges)
