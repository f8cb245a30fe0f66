"""4. Torque budget per configuration, side by side with the scripts a user would write instead.

``statics.torque_budget(robot, q, held)`` with the default options (0.3 kg sphere
or cube from ``robot.place_object(q)``, soft fingers, 8-edge inner cones of
``mu / 2`` and ``gamma / 2``, min-norm forces, capacity included) at the assembly's
grasp and at arm poses around it (hand joints unchanged), on ur5_allegro and panda.
Every method gets the same inputs (q and the placed object, made beforehand);
``torque_budget(robot, q)`` places the object itself.

The peers (:mod:`benchmarks.peers`) compute the same min-norm forces, joint torques
and capacity from the same inputs: a Pinocchio + cvxpy (Clarabel) script rebuilt
per configuration and one with cvxpy ``Parameter``s; a Drake script
(``MultibodyPlant`` from the same URDFs, ``MathematicalProgram`` + ``Solve``)
rebuilt per configuration and one whose programs are built once and updated. Drake
is optional: without it the tables say so. Before anything is timed, Drake's
``g(q)``, contact Jacobians, grasp maps and contact poses are compared with
Pinocchio's (to 1e-9), and every method's answers with the library's (forces
relative to max(1 N, largest force), torques relative to max(1 N m, largest
torque), capacity relative: 1e-5); a disagreement stops the run.

Steps: the budget's own ``timings`` (inputs, placement, kinematics, grasp, forces,
capacity), the peers' (kinematics, program build or update, cvxpy's compilation,
solve), medians per call.

The floor (information, not a target): while one budget runs (after a first one in
the same thread, which creates the thread's ``pin.Data``), every Pinocchio call it
makes (``framesForwardKinematics``, ``computeJointJacobians``,
``updateFramePlacements``, ``getFrameJacobian``, ``computeGeneralizedGravity``, the
``SE3`` products, inverses and adjoints; not the constructors), every PIQP call
(``setup``, ``update``, ``solve``) and every LAPACK call of its certificates
(``numpy.linalg.solve``, ``dgesv``, ``dgeqp3``) is recorded
(:mod:`benchmarks.recording`) and replayed bare; the replay must reproduce the
recorded outputs to 1e-12 before it is timed.
"""

from __future__ import annotations

import os
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

import robots
import robots.spec
from benchmarks.peers import cvxpy_script, drake_script
from benchmarks.peers.script import (
    KINEMATICS_TOLERANCE,
    TOLERANCE,
    Answer,
    Design,
    Job,
    answer_error,
)
from benchmarks.recording import (
    LAPACK_CALLS,
    PINOCCHIO_CALLS,
    PIQP_CALLS,
    Call,
    piqp_solvers,
    recording,
    replay,
    replay_error,
)
from benchmarks.report import (
    Rendered,
    Target,
    doc_body,
    format_time,
    measured_dict,
    measured_from_dict,
    spread,
    table,
)
from benchmarks.timing import QUICK, AnswerMismatch, Method, Repeats, time_methods
from statics import BudgetOptions, HeldObject, torque_budget

TITLE = "4. Torque budget"
#: The robots timed.
ROBOTS = ("ur5_allegro", "panda")
#: Largest difference allowed between replayed and recorded outputs.
FLOOR_TOLERANCE = 1e-12
#: The budget's steps (its ``timings``).
STEPS = ("inputs", "placement", "kinematics", "grasp", "forces", "capacity")
BUDGET = "torque_budget(robot, q, held)"
BUDGET_PLACING = "torque_budget(robot, q) (places the object)"
DRAKE_REBUILT = drake_script.DrakeRebuilt.name
#: The target: the budget's time over Drake's, rebuilt per configuration.
DRAKE_GOAL = 0.5
#: Timing of the full run: 2 s per method in 20 interleaved rounds (on a loaded machine a
#: burst of load then falls on every method alike).
REPEATS = Repeats(warmup=20, budget_s=2.0, min_repeats=10, max_repeats=4000, rounds=20)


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


def record_budget(robot: robots.Assembly, q: np.ndarray, held: HeldObject) -> list[list[Call]]:
    """One budget's Pinocchio, PIQP and LAPACK calls (three lists).

    A budget runs once before, so that what is recorded is what every later budget
    of this thread makes (its ``pin.Data`` exists by then).
    """
    torque_budget(robot, q, held)
    with (
        recording(PINOCCHIO_CALLS) as pin_calls,
        recording(PIQP_CALLS) as piqp_calls,
        recording(LAPACK_CALLS) as lapack_calls,
    ):
        torque_budget(robot, q, held)
    return [pin_calls, piqp_calls, lapack_calls]


def floor_methods(records: Sequence[list[list[Call]]]) -> list[Method]:
    """The recorded calls replayed bare, by library (information rows)."""
    solutions = [[s.result.x.copy() for s in piqp_solvers(r[1])] for r in records]

    def replayed(j: int) -> Callable[[int], None]:
        return lambda i: replay(records[i][j])

    def replay_check(j: int) -> Callable[[Any, int], float]:
        return lambda _, i: replay_error(records[i][j], solutions[i] if j == 1 else ())

    labels = ("Pinocchio", "PIQP", "LAPACK")
    return [
        Method(f"{label} calls, bare", replayed(j), replay_check(j))
        for j, label in enumerate(labels)
    ]


def script_method(script: Any, jobs: Sequence[Job], error: Callable[[Any, int], float]) -> Method:
    """A peer script on the jobs (its inputs prepared beforehand), as a method of the table."""
    prepared = [script.prepare(job) for job in jobs]
    return Method(script.name, lambda i: script(prepared[i]), error)


def peer_scripts(
    name: str, robot: robots.Assembly, design: Design, jobs: Sequence[Job]
) -> tuple[list[Any], dict[str, Any]]:
    """The peer scripts (Drake's when it imports) and what the Drake check found."""
    model, k = robot.model, len(jobs[0].contacts)
    scripts: list[Any] = [
        cvxpy_script.CvxpyRebuilt(model, design, k),
        cvxpy_script.CvxpyParametrized(model, design, k),
    ]
    missing = drake_script.drake_missing()
    if missing is not None:
        return scripts, {"missing": missing}
    plant = drake_script.DrakeRobot(str(robots.spec.builtin_specs()[name]), model)
    error = drake_script.kinematics_error(plant, model, design, list(jobs))
    if not error <= KINEMATICS_TOLERANCE:
        raise AnswerMismatch(
            f"{name}: Drake's kinematics differ from Pinocchio's by {error:.1e} "
            f"> {KINEMATICS_TOLERANCE:.0e}"
        )
    scripts += [
        drake_script.DrakeRebuilt(plant, design, k),
        drake_script.DrakeUpdated(plant, design, k),
    ]
    return scripts, {"missing": None, "kinematics_error": error}


def measure_robot(name: str, quick: bool) -> dict[str, Any]:
    """Check, then time, the budget, the peers and the floor on one robot."""
    load_before = os.getloadavg()[0]
    robot = robots.load(name)
    qs = configurations(robot, 2 if quick else 8)
    held = [robot.place_object(q) for q in qs]
    references = [Answer.of_budget(torque_budget(robot, q, h)) for q, h in zip(qs, held)]
    jobs = [Job.of(robot.model, q, h) for q, h in zip(qs, held)]
    design = Design.of(BudgetOptions(), robot.model.gravity.linear, robot.effort_limits)
    scripts, drake = peer_scripts(name, robot, design, jobs)
    splits: dict[str, list[dict[str, float]]] = {BUDGET: [], BUDGET_PLACING: []}

    def budget(i: int, placing: bool = False) -> Answer:
        b = torque_budget(robot, qs[i]) if placing else torque_budget(robot, qs[i], held[i])
        splits[BUDGET_PLACING if placing else BUDGET].append(dict(b.timings))
        return Answer.of_budget(b)

    def error(answer: Answer, i: int) -> float:
        return answer_error(answer, references[i])

    methods = [
        Method(BUDGET, budget, error),
        Method(BUDGET_PLACING, lambda i: budget(i, placing=True), error),
        *(script_method(s, jobs, error) for s in scripts),
    ]
    records = [record_budget(robot, q, h) for q, h in zip(qs, held)]
    floors = floor_methods(records)
    tolerances = [TOLERANCE] * len(methods) + [FLOOR_TOLERANCE] * len(floors)
    measured = time_methods(
        methods + floors, range(len(qs)), tolerances, QUICK if quick else REPEATS, f"{name}: "
    )
    steps = {
        label: {k: float(np.median([c[k] for c in calls])) for k in (*STEPS, "total")}
        for label, calls in splits.items()
    }
    for s in scripts:
        steps[s.name] = s.laps.medians(s.steps)
    counts = Counter(c.name for c in records[0][0] + records[0][1])
    counts.update(f"LAPACK {c.name}" for c in records[0][2])
    return {
        "robot": name,
        "nv": robot.model.nv,
        "contacts": len(jobs[0].contacts),
        "configurations": len(qs),
        "methods": [measured_dict(m) for m in measured],
        "floors": [m.name for m in floors],
        "steps": steps,
        "calls": dict(counts),
        "drake": drake,
        "load": [load_before, os.getloadavg()[0]],
    }


def measure(quick: bool) -> dict[str, Any]:
    """Every robot of :data:`ROBOTS`."""
    return {"tolerance": TOLERANCE, "robots": {name: measure_robot(name, quick) for name in ROBOTS}}


def ratio(value: float, baseline: float | None) -> str:
    """``value / baseline`` as ``0.52x``, or a dash without a baseline."""
    return "-" if baseline is None else f"{value / baseline:.2f}x"


def steps_cell(steps: Mapping[str, float]) -> str:
    """``kinematics 40.1 us (3%), ...; total 1.20 ms``: each step's median, its share of
    the steps' summed medians, and the median of the calls' totals."""
    parts = {k: v for k, v in steps.items() if k != "total"}
    total = sum(parts.values())
    cells = ", ".join(f"{k} {format_time(v)} ({v / total:.0%})" for k, v in parts.items())
    return f"{cells}; total {format_time(steps['total'])}"


def render_robot(data: Mapping[str, Any]) -> tuple[str, Target]:
    """One robot's tables, and its target."""
    measured = {m["name"]: measured_from_dict(m) for m in data["methods"]}
    ours = measured[BUDGET].timing.median
    drake = measured.get(DRAKE_REBUILT)
    drake_time = None if drake is None else drake.timing.median
    drake_min = None if drake is None else drake.timing.min
    rows = [
        [name, spread(m.timing), f"{m.error:.1e}", ratio(m.timing.median, ours),
         ratio(m.timing.median, drake_time)]
        for name, m in measured.items()
    ]  # fmt: skip
    floor = sum(measured[f].timing.median for f in data["floors"])
    rows.append(["floor (the three above)", format_time(floor), "", ratio(floor, ours), ""])
    calls = ", ".join(f"{n} x{c}" for n, c in data["calls"].items())
    step_rows = [[name, steps_cell(s)] for name, s in data["steps"].items()]
    low, high = data["load"]
    text = (
        f"### {data['robot']} (nv = {data['nv']}, {data['contacts']} contacts, "
        f"{data['configurations']} configurations; load average {low:.2f} before, "
        f"{high:.2f} after)\n\n"
        + drake_line(data["drake"])
        + table(["method", "median (min to max)", "error", "/ budget", "/ Drake rebuilt"], rows)
        + "\nWhere the time goes (medians per call; a step's share of their sum):\n\n"
        + table(["method", "steps"], step_rows)
        + f"\nCalls per budget (the floor's): {calls}.\n"
    )
    target_name = f"{data['robot']}: torque_budget / Drake script rebuilt per configuration"
    if drake_time is None or drake_min is None:
        target = Target(
            target_name, f"<= {DRAKE_GOAL:g}x", "not measured", False, data["drake"]["missing"]
        )
    else:
        placing = measured[BUDGET_PLACING].timing.median / drake_time
        note = (
            f"medians: budget {format_time(ours)}, Drake {format_time(drake_time)} (the placed "
            f"object given to both); placing the object itself: {placing:.2f}x; ratio of the "
            f"minima: {measured[BUDGET].timing.min / drake_min:.2f}x"
        )
        target = Target.at_most(target_name, ours / drake_time, DRAKE_GOAL, note)
    return text, target


def drake_line(drake: Mapping[str, Any]) -> str:
    """What the Drake check found, or why Drake was not measured."""
    if drake["missing"] is not None:
        return f"Drake not measured: {drake['missing']}.\n\n"
    return (
        f"Drake's g(q), contact Jacobians, grasp maps and contact poses agree with "
        f"Pinocchio's to {drake['kinematics_error']:.1e} "
        f"(tolerance {KINEMATICS_TOLERANCE:.0e}).\n\n"
    )


def render(data: Mapping[str, Any]) -> Rendered:
    """A table per robot; the Drake targets."""
    texts, targets = [doc_body(__doc__)], []
    texts.append(
        f"`error`: the largest disagreement with the library's answers (tolerance "
        f"{data['tolerance']:.0e}; the floor's replays: {FLOOR_TOLERANCE:.0e}). `/ budget`: "
        f"time over `{BUDGET}`'s.\n"
    )
    for robot in data["robots"].values():
        text, target = render_robot(robot)
        texts.append(text)
        targets.append(target)
    return Rendered("\n".join(texts), targets)
