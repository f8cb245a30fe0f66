"""A search for budgets that no solver decides, and for sweeps that disagree with them.

For each built-in robot: ``n`` configurations drawn uniformly within the joint limits of
the joints that carry the hand (the arm; a hand on a fixed base moves its fingers by up
to 0.02 rad around its grasp), the object held as ``statics.sweep`` holds it (placed at
``q_grasp``, fixed in the hand); the masses swept through the capacity: a sweep at each
of the capacity's quantiles (10, 50, 90 %) times 0.5, 1 and 1.5, and at the nominal
0.3 kg. Every row of every sweep is compared with ``statics.torque_budget(robot, Q[i],
result.held(i), result.options)`` (status, utilisation, capacity and what binds it,
friction use, to 1e-9) and every status counted. At the capacity of each configuration
itself (where the feasible set of the torque-aware and max-margin LPs is one point),
the three objectives are budgeted too.

    python -m benchmarks.lp_search --samples 2000     # per robot (the full search)

Exit status 1 if any budget is ``SOLVER_FAILED`` or any row disagrees. In the benchmark
run (``python -m benchmarks``) it searches :data:`SAMPLES` configurations per robot
(quick: :data:`QUICK_SAMPLES` on two robots); the targets are no failure and no
disagreement.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import Counter
from collections.abc import Mapping
from typing import Any

import numpy as np

import robots
import statics
from benchmarks.report import Rendered, Target, doc_body, table
from statics.manipulator.sweep import BUDGET_STATUSES, CAPACITY_STATUSES

#: The robots searched.
ROBOTS = ("so101", "panda", "ur5_allegro", "allegro", "z1", "g1_dex3")
#: Fractions of the capacity's quantiles at which the sweeps run.
FACTORS = (0.5, 1.0, 1.5)
#: Largest difference between a sweep's row and its budget.
TOLERANCE = 1e-9
TITLE = "8. LP search: budgets that no solver decides"
#: Configurations per robot in the benchmark run, and in its quick mode (two robots).
SAMPLES, QUICK_SAMPLES = 500, 20


def configurations(robot: robots.Assembly, n: int, seed: int) -> np.ndarray:
    """``n`` configurations: the arm's joints uniform within their limits, or a hand on a
    fixed base's fingers within 0.02 rad of its grasp."""
    model = robot.model
    rng = np.random.default_rng(seed)
    lower, upper = model.lowerPositionLimit, model.upperPositionLimit
    fingers = {j for tip in robot.fingertips for j in tip.joints}
    arm = [
        model.joints[j].idx_q
        for j in range(1, model.njoints)
        if model.names[j] not in fingers and model.nqs[j] == 1
    ]
    Q = np.tile(robot.q_grasp, (n, 1))
    if arm:
        Q[:, arm] = rng.uniform(lower[arm], upper[arm], (n, len(arm)))
    else:
        Q += rng.uniform(-0.02, 0.02, Q.shape)
    return np.clip(Q, lower, upper)


def disagreement(result: statics.Sweep, i: int, b: statics.TorqueBudget) -> float:
    """The largest difference between row i of a sweep and its budget (inf: a status)."""
    point = result[i]
    if point.status is not b.status or point.capacity is None:
        return np.inf
    if (point.capacity.status, point.capacity.binding_joints) != (
        b.capacity.status,
        b.capacity.binding_joints,
    ) or point.capacity.binding_contacts != b.capacity.binding_contacts:
        return np.inf
    uses = np.array([c.friction_utilisation for c in b.contacts])
    return float(
        max(
            np.max(np.abs(point.utilisation - b.utilisation)),
            abs(point.capacity.value - b.capacity.value),
            np.max(np.abs(point.friction_utilisation - uses)),
        )
    )


def check_sweep(robot: robots.Assembly, Q: np.ndarray, mass: float) -> dict[str, Any]:
    """One sweep at ``mass``, every row against its budget: counts and disagreements."""
    result = statics.sweep(robot, Q, object_mass=mass)
    statuses: Counter[str] = Counter()
    bad = []
    for i, q in enumerate(Q):
        b = statics.torque_budget(robot, q, result.held(i), result.options)
        statuses[b.status.name] += 1
        statuses[f"capacity {b.capacity.status.name}"] += 1
        if disagreement(result, i, b) > TOLERANCE:
            bad.append(i)
    sweep_codes = Counter(BUDGET_STATUSES[c].name for c in result.status)
    codes = () if result.capacity_status is None else result.capacity_status
    sweep_codes.update(f"capacity {CAPACITY_STATUSES[c].name}" for c in codes)
    return {"mass": mass, "budget": dict(statuses), "sweep": dict(sweep_codes), "disagree": bad}


def at_capacity(robot: robots.Assembly, Q: np.ndarray, count: int) -> Counter[str]:
    """The three objectives at exactly each configuration's own capacity (the first
    ``count`` configurations that hold something)."""
    result = statics.sweep(robot, Q[:count], capacity=True)
    statuses: Counter[str] = Counter()
    for i in range(len(result)):
        if result.capacity is None or not 0.0 < result.capacity[i] < 1e5:
            continue
        for objective in ("min_norm", "torque_aware", "max_margin"):
            b = statics.torque_budget(
                robot,
                Q[i],
                result.held(i),
                object_mass=float(result.capacity[i]),
                objective=objective,
            )
            statuses[f"{objective} {b.status.name}"] += 1
    return statuses


def search(name: str, n: int, seed: int = 0) -> dict[str, Any]:
    """The whole search on one robot (module docstring)."""
    robot = robots.load(name)
    Q = configurations(robot, n, seed)
    nominal = statics.sweep(robot, Q)
    found = np.zeros(0) if nominal.capacity is None else nominal.capacity
    capacities = found[np.isfinite(found) & (found > 0)]
    quantiles = np.quantile(capacities, (0.1, 0.5, 0.9)) if capacities.size else np.zeros(0)
    masses = [0.3, *sorted({float(f * c) for c in quantiles for f in FACTORS})]
    sweeps = [check_sweep(robot, Q, m) for m in masses]
    failed = sum(s["budget"].get("SOLVER_FAILED", 0) for s in sweeps)
    failed += sum(s["budget"].get("capacity SOLVER_FAILED", 0) for s in sweeps)
    exact = at_capacity(robot, Q, min(n, 200))
    failed += sum(v for k, v in exact.items() if k.endswith("SOLVER_FAILED"))
    return {
        "robot": name,
        "configurations": n,
        "budgets": n * len(masses) + sum(exact.values()),
        "solver_failed": failed,
        "disagreements": sum(len(s["disagree"]) for s in sweeps),
        "sweeps": sweeps,
        "at_capacity": dict(exact),
    }


def measure(quick: bool) -> dict[str, Any]:
    """The search on every robot (quick: a few configurations of two)."""
    names, n = (ROBOTS[:2], QUICK_SAMPLES) if quick else (ROBOTS, SAMPLES)
    start = time.perf_counter()
    reports = [search(name, n) for name in names]
    return {"reports": reports, "seconds": time.perf_counter() - start}


def render(data: Mapping[str, Any]) -> Rendered:
    """One row per robot; the targets: no budget undecided, no sweep row disagreeing."""
    rows = [
        [
            r["robot"],
            str(r["configurations"]),
            str(r["budgets"]),
            str(r["solver_failed"]),
            str(r["disagreements"]),
        ]
        for r in data["reports"]
    ]
    header = ["robot", "configurations", "budgets", "SOLVER_FAILED", "sweep rows disagreeing"]
    failed = sum(r["solver_failed"] for r in data["reports"])
    disagree = sum(r["disagreements"] for r in data["reports"])
    budgets = sum(r["budgets"] for r in data["reports"])
    text = doc_body(__doc__) + "\n" + table(header, rows)
    text += f"\n{budgets} budgets in {data['seconds']:.0f} s.\n"
    targets = [
        Target("budgets SOLVER_FAILED", "0", str(failed), failed == 0),
        Target("sweep rows disagreeing with their budget", "0", str(disagree), disagree == 0),
    ]
    return Rendered(text, targets)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=2000, help="configurations per robot")
    parser.add_argument("--robots", nargs="+", default=list(ROBOTS))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", help="write every count as JSON")
    args = parser.parse_args(argv)
    found, start = [], time.perf_counter()
    for name in args.robots:
        report = search(name, args.samples, args.seed)
        found.append(report)
        print(
            f"{name}: {report['budgets']} budgets over {args.samples} configurations, "
            f"{report['solver_failed']} SOLVER_FAILED, {report['disagreements']} rows where "
            f"the sweep and the budget disagree ({time.perf_counter() - start:.0f} s)",
            flush=True,
        )
    if args.json:
        with open(args.json, "w") as stream:
            json.dump(found, stream, indent=1)
    bad = sum(r["solver_failed"] + r["disagreements"] for r in found)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
