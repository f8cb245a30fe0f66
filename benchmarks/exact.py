"""10. Exact friction cones: their cost beside the polygons', and what the polygons miss.

- **Budgets**: ``torque_budget(robot, q)`` (8-edge inner polygons, the default) and
  ``torque_budget(robot, q, cone="exact")`` (second-order cones in Clarabel, with the
  polygons' bracket: two more capacity LPs and min-norm QPs) on ur5_allegro and panda at
  arm poses within 0.2 rad of the grasp, interleaved; beside them the Pinocchio + cvxpy
  script with the same exact cones, rebuilt per configuration
  (:mod:`benchmarks.peers.cvxpy_exact`), its forces and capacity checked equal to the
  exact budget's first (1e-5, relative).
- **Sweeps**: ``statics.sweep`` with each cone on the same poses, one core.
- **The default's error**: the capacity at q_grasp of every built-in robot with the inner
  and outer 8-edge polygons and the exact cones (``README.md`` shows this table; a test
  checks it against the library).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any

import numpy as np

import robots
import statics
from benchmarks.capacity import sweep_configurations
from benchmarks.peers.cvxpy_exact import exact_budget
from benchmarks.report import (
    TIMING_HEADER,
    Rendered,
    Target,
    doc_body,
    measured_dict,
    measured_from_dict,
    table,
    timing_cells,
)
from benchmarks.timing import FULL, QUICK, Method, time_methods

TITLE = "10. Exact friction cones"
ROBOTS = ("ur5_allegro", "panda")
SWEEP_ROBOT = "ur5_allegro"
#: Targets: an exact budget at most 3x a polyhedral one; an exact sweep at 1,000/s.
BUDGET_RATIO, SWEEP_RATE = 3.0, 1000.0


def default_against_exact() -> list[dict[str, Any]]:
    """Each built-in robot's capacity at q_grasp: inner, exact and outer cones."""
    rows = []
    for name in robots.available():
        assembly = robots.load(name)
        exact = statics.torque_budget(assembly, assembly.q_grasp, cone="exact")
        inner, outer = exact.bracket.capacity if exact.bracket else (np.nan, np.nan)
        rows.append({"robot": name, "inner": inner, "exact": exact.capacity.value, "outer": outer})
    return rows


def capacity_table(rows: list[Mapping[str, Any]]) -> str:
    """The markdown table of :func:`default_against_exact` (the README's)."""
    return table(
        ["robot", "inner (default) [kg]", "exact [kg]", "inner / exact", "outer [kg]"],
        [
            [
                r["robot"],
                f"{r['inner']:.4f}",
                f"{r['exact']:.4f}",
                f"{r['inner'] / r['exact']:.3f}",
                f"{r['outer']:.4f}",
            ]
            for r in rows
        ],
    )


def relative(a: float, b: float) -> float:
    return abs(a - b) / max(abs(b), 1e-3)


def measure_budgets(name: str, quick: bool) -> dict[str, Any]:
    assembly = robots.load(name)
    Q = sweep_configurations(assembly, 4 if quick else 20)
    held = assembly.place_object(assembly.q_grasp)
    exact = [statics.torque_budget(assembly, q, held, cone="exact") for q in Q]
    model, data = assembly.model, assembly.model.createData()
    limits = np.asarray(assembly.effort_limits, dtype=float)
    options = exact[0].options.replace(passive_internal_forces="allow")

    def peer_error(answer: tuple[np.ndarray, float], i: int) -> float:
        f, capacity = answer
        reference = statics.torque_budget(assembly, Q[i], held, options)
        scale = max(1.0, float(np.abs(reference.forces.forces).max()))
        forces = float(np.abs(f - reference.forces.forces).max()) / scale
        return max(forces, relative(capacity, reference.capacity.value))

    methods = [
        Method(
            "torque_budget (8-edge polygons)",
            lambda q: statics.torque_budget(assembly, q, held),
            lambda b, i: 0.0,
        ),
        Method(
            "torque_budget(cone='exact')",
            lambda q: statics.torque_budget(assembly, q, held, cone="exact"),
            lambda b, i: relative(b.capacity.value, exact[i].capacity.value),
        ),
        Method(
            "Pinocchio + cvxpy, exact cones, rebuilt",
            lambda q: exact_budget(model, data, limits, q, held, options),
            peer_error,
        ),
    ]
    repeats = QUICK if quick else FULL
    measured = time_methods(methods, list(Q), [0.0, 1e-9, 1e-5], repeats, f"{name}: ")
    return {"configurations": len(Q), "methods": [measured_dict(m) for m in measured]}


def measure_sweep(quick: bool) -> dict[str, float]:
    assembly = robots.load(SWEEP_ROBOT)
    n = 50 if quick else 1000
    Q = sweep_configurations(assembly, n)
    rates: dict[str, float] = {}
    for cone in ("inner", "exact"):
        best = 0.0
        for _ in range(1 if quick else 3):
            start = time.perf_counter()
            statics.sweep(assembly, Q, cone=cone)
            best = max(best, n / (time.perf_counter() - start))
        rates[cone] = best
    return rates


def measure(quick: bool) -> dict[str, Any]:
    return {
        "budgets": {name: measure_budgets(name, quick) for name in ROBOTS},
        "sweep": measure_sweep(quick),
        "capacities": default_against_exact(),
    }


def render(data: Mapping[str, Any]) -> Rendered:
    text, targets, rows = doc_body(__doc__), [], []
    for name, found in data["budgets"].items():
        measured = [measured_from_dict(m) for m in found["methods"]]
        rows += [[name, m.name, *timing_cells(m)] for m in measured]
        polygons, exact, peer = (m.timing.median for m in measured)
        targets.append(
            Target.at_most(f"exact budget / polyhedral, {name}", exact / polygons, BUDGET_RATIO)
        )
        targets.append(Target.at_most(f"exact budget / cvxpy script, {name}", exact / peer, 1.0))
    text += "\n" + table(["robot", "method", *TIMING_HEADER], rows)
    sweep = data["sweep"]
    text += "\n" + table(
        ["sweep, " + SWEEP_ROBOT, "configurations/s"],
        [[cone, f"{rate:.0f}"] for cone, rate in sweep.items()],
    )
    targets.append(
        Target(
            f"exact sweep, {SWEEP_ROBOT}, one core",
            f">= {SWEEP_RATE:g}/s",
            f"{sweep['exact']:.0f}/s",
            sweep["exact"] >= SWEEP_RATE,
        )
    )
    text += "\nCapacity at q_grasp, 8-edge polygons and exact cones (S = 2):\n\n"
    text += capacity_table(data["capacities"])
    return Rendered(text, targets)
