"""Torque budget: can this robot hold this object at q, and with what margin?

:func:`torque_budget` runs the steps of :mod:`.steps` in order (Murray, Li and
Sastry 1994, ch. 5, for the grasp statics) and returns a :class:`TorqueBudget`.
Its options are one :class:`BudgetOptions` (:mod:`.options`).

Safety factor S on friction (gripper sizing): the forces must lie in the
cones of ``mu / S`` and ``gamma / S`` (the design cones), while the friction
use is reported against the true ``mu`` and ``gamma``, so that it is at most
``1 / S``. Gripper makers size a friction grip by ``F_grip = m g S / (mu n)``
for n fingers, with S = 2 as the usual value; :data:`DEFAULT_SAFETY_FACTOR`
is 2. S = 1 is the textbook answer, whose min-norm forces sit on the friction
boundary (and slip in simulation). ``min_normal_force`` [N] adds a squeeze:
every contact pushes at least that hard. Both apply to the capacity too.

Thread safe: each thread works in a ``pin.Data`` of its own
(:func:`statics.scratch.thread_data`), and the result holds copies of every array
it was given. Bad input (no robot, q outside the joint limits unless allowed, a
mass or friction coefficient that is not a real number in range, badly shaped or
non-finite arrays; an override that is not an option: ``UnknownNameError``) raises a
:class:`statics.StaticsError` before any work.

A solver failure is never reported as a physical outcome
(:mod:`statics.solvers.result`): the forces then carry ``MAX_ITER`` or
``NUMERICAL_ERROR`` and the budget ``SOLVER_FAILED``; a failed capacity LP
is ``CapacityStatus.SOLVER_FAILED``, not "no load can be held".
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from statics.manipulator.budget import steps
from statics.manipulator.budget.bracket import bracket
from statics.manipulator.budget.capacity import capacity_at
from statics.manipulator.budget.document import (
    BUDGET_SCHEMA,
    BudgetInputs,
    inputs_document,
    read_inputs,
)
from statics.manipulator.budget.objectives import forces
from statics.manipulator.budget.options import (
    DEFAULT_SAFETY_FACTOR,
    BudgetObjective,
    BudgetOptions,
    PassiveForces,
)
from statics.manipulator.budget.result import (
    CAPACITY_CEILING,
    Bracket,
    BudgetContact,
    BudgetStatus,
    Capacity,
    CapacityStatus,
    TorqueBudget,
)
from statics.manipulator.torques import velocity_names
from statics.types import HeldObject, Robot


def torque_budget(
    robot: Robot,
    q: npt.ArrayLike,
    held: HeldObject | None = None,
    options: BudgetOptions | None = None,
    **overrides: Any,
) -> TorqueBudget:
    """Joint torques that hold an object at configuration q, and the margins left.

    Args:
        robot: the assembly (``robots.load(name)``); q: its configuration (nq,).
        held: object pose and contacts; default ``robot.place_object(q)``.
        options: a :class:`BudgetOptions` (default: its defaults); ``overrides``
            change some of them by name (``object_mass=1.0``...).

    Raises:
        UnknownNameError, InvalidValueError, ShapeError, NonFiniteError: (module docstring)
    """
    clock = steps.Clock()
    options = BudgetOptions.of(options, **overrides)
    at = steps.setup(robot, q, held, options, clock)
    kin, grasp, loads, design = at.kin, at.grasp, at.loads, at.design
    found = forces(grasp, design, loads.w_ext, options)
    tau = kin.tau_gravity + kin.T @ found.chosen.forces
    clock.lap("forces")
    names = velocity_names(robot.model)
    held_capacity = capacity_at(grasp, design, options, loads, at.oRw, names)
    polygons = bracket(grasp, options, (found, design), loads, at.oRw, names)
    clock.lap("capacity")
    return TorqueBudget(
        status=steps.statuses([found.chosen.status], tau[None], at.inputs.limits)[0],
        robot=robot.name,
        q=at.inputs.q,
        joint_names=names,
        tau_gravity=kin.tau_gravity,
        tau_grasp=tau - kin.tau_gravity,
        tau=tau,
        limits=at.inputs.limits,
        limits_source=at.inputs.sources,
        contact_poses=np.array([wMc.homogeneous for wMc in kin.wMcs]),
        forces=found.chosen,
        w_ext=loads.w_ext,
        held=at.held,
        options=options,
        same_as_min_norm=found.same_as_min_norm,
        passive_internal=design.passive,
        capacity=held_capacity,
        bracket=polygons,
        timings=clock.total(),
    )


__all__ = [
    "BUDGET_SCHEMA",
    "CAPACITY_CEILING",
    "DEFAULT_SAFETY_FACTOR",
    "Bracket",
    "BudgetContact",
    "BudgetInputs",
    "BudgetObjective",
    "BudgetOptions",
    "BudgetStatus",
    "Capacity",
    "CapacityStatus",
    "PassiveForces",
    "TorqueBudget",
    "inputs_document",
    "read_inputs",
    "torque_budget",
]
