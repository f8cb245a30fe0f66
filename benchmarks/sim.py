"""6. MuJoCo check of a torque budget: ``statics.simulate_hold`` on the default job.

``simulate_hold(robot, budget, duration=2.0)``: the MuJoCo model built from
the assembly (``MjSpec``, meshes included), then 2 s of simulation at a
0.2 ms step (10,000 steps). The budget holds a 0.3 kg object at the
assembly's grasp: the default budget, forces in the cones of ``mu / 2`` and
``gamma / 2`` (safety factor S = 2); it is simulated with the true
``mu = 0.5``, ``gamma = 0.005 m``. Each run must report the object ``HELD`` before it is
timed. Times are wall times of whole calls (medians of a few); ``build`` and
``simulate`` are the call's own split. There is no other tool to compare
with: the reference is real time (2 s simulated).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any

import numpy as np

import robots
from benchmarks.report import Rendered, Target, doc_body, format_time, table
from benchmarks.timing import AnswerMismatch
from statics import HoldStatus, simulate_hold, torque_budget

TITLE = "6. MuJoCo hold check"
ROBOTS = ("ur5_allegro", "allegro", "panda")
#: The command line's default robot: the target is on it.
TARGET_ROBOT = "ur5_allegro"
#: A user should get the verdict within this many seconds.
TARGET_SECONDS = 5.0
MU, GAMMA = 0.5, 0.005


def measure(quick: bool) -> dict[str, Any]:
    """Wall time of simulate_hold for 2 s of simulation (quick: 0.1 s, one call per robot)."""
    duration, repeats = (0.1, 1) if quick else (2.0, 5)
    robots_data: dict[str, Any] = {}
    for name in ROBOTS:
        robot = robots.load(name)
        budget = torque_budget(robot, robot.q_grasp, mu=MU, gamma=GAMMA)  # S = 2, the default
        results, totals = [], []
        for _ in range(repeats):
            start = time.perf_counter()
            result = simulate_hold(robot, budget, duration, mu=MU, gamma=GAMMA)
            totals.append(time.perf_counter() - start)
            results.append(result)
            if result.status is not HoldStatus.HELD:
                raise AnswerMismatch(f"{name}: the object was {result.status.name}, not HELD")
        simulate = float(np.median([r.wall_times["simulate"] for r in results]))
        robots_data[name] = {
            "total_s": totals,
            "build_s": float(np.median([r.wall_times["build"] for r in results])),
            "simulate_s": simulate,
            "real_time_factor": duration / simulate,
            "max_drift_m": max(r.max_translation_drift for r in results),
        }
    return {"duration_s": duration, "robots": robots_data}


def render(data: Mapping[str, Any]) -> Rendered:
    """One row per robot; the target on the command line's default robot."""
    duration, rows, targets = data["duration_s"], [], []
    for name, r in data["robots"].items():
        total = float(np.median(r["total_s"]))
        rows.append(
            [
                name,
                format_time(total),
                format_time(r["build_s"]),
                format_time(r["simulate_s"]),
                f"{r['real_time_factor']:.1f}x",
                f"{1e3 * r['max_drift_m']:.3f} mm",
            ]
        )
        if name == TARGET_ROBOT:
            targets.append(
                Target(
                    f"simulate_hold, {name}, {duration:g} s simulated",
                    f"<= {TARGET_SECONDS:g} s",
                    format_time(total),
                    total <= TARGET_SECONDS,
                    "model build + simulation, one call",
                )
            )
    header = ["robot", "total", "build", "simulate", "faster than real time", "max drift"]
    text = f"{doc_body(__doc__)}\n{duration:g} s simulated.\n\n{table(header, rows)}"
    return Rendered(text, targets)
