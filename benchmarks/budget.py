"""4. Torque budget per configuration, against the raw cost of the calls it makes.

``statics.torque_budget(robot, q)`` (0.3 kg sphere or cube, soft fingers,
8-edge cones, capacity search included) at the assembly's grasp and at arm
poses around it (hand joints unchanged), split by its own ``timings``.

The floor: while one budget runs (after a first one in the same thread,
which creates the thread's ``pin.Data``), every Pinocchio call it makes
(``createData`` if it ever does, ``framesForwardKinematics``, ``computeJointJacobians``,
``updateFramePlacements``, ``getFrameJacobian``, ``computeGeneralizedGravity``,
and the ``SE3`` products, inverses and adjoints; not the ``SE3`` constructors)
every PIQP call (``setup``, ``update``, ``solve``) and every LAPACK call of
the certificates that make the forces and the capacity exact optima
(``numpy.linalg.solve``, LAPACK's ``dgesv`` and ``dgeqp3``) is recorded with its arguments
(the functions are wrapped while that one budget runs, then restored);
replaying those calls bare is the cost of the work itself. The replay must
reproduce the recorded outputs (Pinocchio's arrays, PIQP's solutions, the
solves' results) to 1e-12 before it is timed. ``total / floor`` is how much
the Python layer (validation, placement, the certificates' checks, result
objects) adds. ``held given``
times the budget with the object placement (``robot.place_object(q)``,
robots package) computed beforehand.

Three parts of that Python layer are timed on their own, each checked against
what the budget made: its input checks (the object given), the object
placement, and building the result object from a budget's fields. The floor is
information (what the Python layer adds to the calls it makes), not a target.
"""

from __future__ import annotations

import contextlib
import dataclasses
from collections import Counter
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
import piqp
import scipy.linalg.lapack

import robots
from benchmarks.report import Report, doc_body, format_time, measured_dict, spread, table
from benchmarks.timing import FULL, QUICK, Method, time_methods
from statics import HeldObject, TorqueBudget, torque_budget
from statics.manipulator.budget import BudgetOptions, steps

#: The robots timed.
ROBOTS = ("ur5_allegro", "panda")
#: Largest difference allowed between replayed and recorded outputs.
TOLERANCE = 1e-12
#: The calls recorded: (owner, attribute).
PINOCCHIO_CALLS = [
    (pin.Model, "createData"),
    *(
        (pin, name)
        for name in (
            "framesForwardKinematics",
            "computeJointJacobians",
            "updateFramePlacements",
            "getFrameJacobian",
            "computeGeneralizedGravity",
        )
    ),
    *(
        (pin.SE3, name)
        for name in ("__mul__", "act", "actInv", "inverse", "toActionMatrix", "toDualActionMatrix")
    ),
]
PIQP_CALLS = [
    (solver, name)
    for solver in (piqp.DenseSolver, piqp.SparseSolver)
    for name in ("setup", "update", "solve")
]
LAPACK_CALLS = [(np.linalg, "solve"), *((scipy.linalg.lapack, f) for f in ("dgesv", "dgeqp3"))]
STEPS = ("inputs", "placement", "kinematics", "grasp", "forces", "capacity", "total")


@dataclass(frozen=True)
class Call:
    """One recorded call and its array output (None if it returned none)."""

    name: str
    fn: Callable[..., Any]
    args: tuple[Any, ...]
    kwargs: dict[str, Any]
    output: np.ndarray | None


@contextlib.contextmanager
def recording(targets: Sequence[tuple[Any, str]]) -> Iterator[list[Call]]:
    """Record every call of the ``(owner, attribute)`` functions or methods while inside."""
    calls: list[Call] = []
    saved = [(owner, name, getattr(owner, name)) for owner, name in targets]

    def recorder(name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        def record(*args: Any, **kwargs: Any) -> Any:
            result = fn(*args, **kwargs)
            calls.append(Call(name, fn, args, kwargs, array_output(result)))
            return result

        return record

    for owner, name, fn in saved:
        setattr(owner, name, recorder(name, fn))
    try:
        yield calls
    finally:
        for owner, name, fn in saved:
            setattr(owner, name, fn)


def array_output(result: Any) -> np.ndarray | None:
    """A copy of an array result, or of the first of a tuple (LAPACK's factors); PIQP's
    solutions are read from the solvers instead."""
    if isinstance(result, tuple) and result:
        result = result[0]
    return result.copy() if isinstance(result, np.ndarray) else None


def replay(calls: Sequence[Call]) -> None:
    """Make the recorded calls again, with the same arguments."""
    for call in calls:
        call.fn(*call.args, **call.kwargs)


def replay_error(calls: Sequence[Call], solutions: Sequence[np.ndarray]) -> float:
    """Replay, then the largest difference from the recorded outputs and PIQP solutions."""
    errors = [0.0]
    for call in calls:
        output = array_output(call.fn(*call.args, **call.kwargs))
        if call.output is not None and output is not None:
            errors.append(float(np.max(np.abs(output - call.output), initial=0.0)))
    for solver, x in zip(piqp_solvers(calls), solutions):
        errors.append(float(np.max(np.abs(solver.result.x - x))))
    return max(errors)


def piqp_solvers(calls: Sequence[Call]) -> list[Any]:
    """The PIQP solver objects of the recorded calls, in order of first use."""
    kinds = (piqp.DenseSolver, piqp.SparseSolver)
    solves = [c.args[0] for c in calls if c.name == "solve" and isinstance(c.args[0], kinds)]
    return list(dict.fromkeys(solves))


def configurations(robot: robots.Assembly, count: int) -> list[np.ndarray]:
    """The grasp configuration and arm poses around it (+-0.15 rad; hand joints unchanged)."""
    model = robot.model
    finger_joints = {j for tip in robot.fingertips for j in tip.joints}
    arm = [
        model.joints[i].idx_q
        for i, name in enumerate(model.names)
        if i > 0 and name not in finger_joints
    ]
    rng = np.random.default_rng(4)
    qs = [np.array(robot.q_grasp)]
    for _ in range(count - 1):
        q = np.array(robot.q_grasp)
        q[arm] += rng.uniform(-0.15, 0.15, len(arm))
        qs.append(q)
    return qs


@dataclass(frozen=True)
class Recorded:
    """One budget's recorded calls and what it computed."""

    tau: np.ndarray
    pinocchio: list[Call]
    piqp: list[Call]
    lapack: list[Call]
    solutions: list[np.ndarray]


def record_budget(robot: robots.Assembly, q: np.ndarray) -> Recorded:
    """Run one budget while recording its Pinocchio, PIQP and LAPACK calls.

    A budget runs once before, so that what is recorded is what every later
    budget of this thread makes (its ``pin.Data`` exists by then).
    """
    torque_budget(robot, q)
    with (
        recording(PINOCCHIO_CALLS) as pin_calls,
        recording(PIQP_CALLS) as piqp_calls,
        recording(LAPACK_CALLS) as lapack_calls,
    ):
        b = torque_budget(robot, q)
    solutions = [solver.result.x.copy() for solver in piqp_solvers(piqp_calls)]
    return Recorded(b.tau.copy(), pin_calls, piqp_calls, lapack_calls, solutions)


def python_parts(
    robot: robots.Assembly, qs: Sequence[np.ndarray], held: Sequence[HeldObject]
) -> list[Method]:
    """Three parts of the budget's Python layer, each checked against what the budget
    itself made: its input checks (the object given), the object placement, and the
    result object built from a budget's fields."""
    options = BudgetOptions()
    made = [torque_budget(robot, q, h) for q, h in zip(qs, held)]
    fields = [{f.name: getattr(b, f.name) for f in dataclasses.fields(b)} for b in made]

    def placed_error(placed: HeldObject, i: int) -> float:
        return float(np.max(np.abs(placed.wMo.homogeneous - held[i].wMo.homogeneous)))

    return [
        Method(
            "its input checks (held given)",
            lambda i: steps.check_inputs(robot, qs[i], held[i], options),
            lambda inputs, i: float(np.max(np.abs(inputs.q - qs[i]))),
        ),
        Method("its object placement", lambda i: robot.place_object(qs[i]), placed_error),
        Method(
            "its result object (TorqueBudget(...))",
            lambda i: TorqueBudget(**fields[i]),
            lambda b, i: float(np.max(np.abs(b.tau - made[i].tau))),
        ),
    ]


def run_robot(name: str, quick: bool) -> tuple[str, dict[str, Any]]:
    """Time one robot's budgets and their floor (information, not a target); markdown and
    data."""
    robot = robots.load(name)
    qs = configurations(robot, 2 if quick else 8)
    records = [record_budget(robot, q) for q in qs]
    held = [robot.place_object(q) for q in qs]
    splits: list[dict[str, float]] = []

    def budget(i: int) -> np.ndarray:
        b = torque_budget(robot, qs[i])
        splits.append(dict(b.timings))
        return b.tau

    def tau_error(tau: np.ndarray, i: int) -> float:
        return float(np.max(np.abs(tau - records[i].tau)))

    methods = [
        Method("torque_budget", budget, tau_error),
        Method(
            "torque_budget, held given",
            lambda i: torque_budget(robot, qs[i], held[i]).tau,
            tau_error,
        ),
        Method(
            "Pinocchio calls, bare",
            lambda i: replay(records[i].pinocchio),
            lambda _, i: replay_error(records[i].pinocchio, []),
        ),
        Method(
            "PIQP calls, bare",
            lambda i: replay(records[i].piqp),
            lambda _, i: replay_error(records[i].piqp, records[i].solutions),
        ),
        Method(
            "LAPACK calls, bare",
            lambda i: replay(records[i].lapack),
            lambda _, i: replay_error(records[i].lapack, []),
        ),
    ]
    methods += python_parts(robot, qs, held)
    measured = time_methods(methods, range(len(qs)), TOLERANCE, QUICK if quick else FULL)
    total, held_total, pin_floor, piqp_floor, lapack_floor, *parts = (
        m.timing.median for m in measured
    )
    floor = pin_floor + piqp_floor + lapack_floor
    split = {k: float(np.median([s[k] for s in splits])) for k in STEPS}

    counts = Counter(c.name for c in records[0].pinocchio + records[0].piqp)
    counts.update(f"LAPACK {c.name}" for c in records[0].lapack)
    calls = ", ".join(f"{n} x{c}" for n, c in counts.items())
    rows = [[f"step: {k}", format_time(v), f"{v / split['total']:.0%}"] for k, v in split.items()]
    rows += [[m.name, spread(m.timing), f"{m.timing.median / total:.0%}"] for m in measured]
    rows.append(["floor (Pinocchio + PIQP + LAPACK)", format_time(floor), f"{floor / total:.0%}"])
    text = (
        f"### {name} (nv = {robot.model.nv}, {len(qs)} configurations)\n\n"
        f"Calls per budget: {calls}.\n\n"
        + table(["", "median (min to max)", "of total"], rows)
        + f"\n`total / floor` = {total / floor:.2f}x; held given: {held_total / floor:.2f}x.\n"
        f"\nIts input checks, the object placement and the result object take "
        f"{format_time(sum(parts))} of the Python layer.\n"
    )
    data = {
        "robot": name,
        "configurations": len(qs),
        "split": split,
        "calls": dict(counts),
        "methods": [measured_dict(m) for m in measured],
        "floor": floor,
        "total_over_floor": total / floor,
        "held_given_over_floor": held_total / floor,
        "checks_placement_result": sum(parts),
    }
    return text, data


def run(quick: bool) -> Report:
    """Every robot of :data:`ROBOTS`."""
    texts, data = [doc_body(__doc__)], {}
    for name in ROBOTS:
        text, data[name] = run_robot(name, quick)
        texts.append(text)
    return Report("budget", "4. Torque budget", "\n".join(texts), data, [])
