"""9. Wrench capacity: force polytopes against pycapacity, extents, margins and sweeps.

- **Force polytope of an arm** (a rigid attachment: ``robots/specs/examples/``
  ``panda_payload.toml`` and ``ur5_tool.toml``), at configurations drawn within the arm's
  joint limits, gravity as the bias: ``statics.force_polytope(robot, q, model="rigid",
  object_mass=0.0)`` against the script a pycapacity user writes (Pinocchio's
  ``LOCAL_WORLD_ALIGNED`` Jacobian of the attachment frame and gravity torques, then
  ``pycapacity.robot.force_polytope(J, t_max, t_min, t_bias)``; Skuric, Padois and Daney
  2021). Answers checked first: the volumes equal to 1e-6 (relative), minus our vertices
  being pycapacity's (the extra load resisted is minus the force the arm applies).
- **Extents** (``WrenchCapacity.support``) along 100 random unit wrench directions on
  ur5_allegro at its grasp, each call from the same ``WrenchCapacity``.
- **Margins**: the whole ``statics.wrench_capacity`` call on ur5_allegro (set-up, the 12
  axes and both margins), and its margins' share (``timings["margins"]``).
- **Sweeps with the margins**: ``statics.sweep(..., wrench_margin=True)`` on one core,
  arm poses within 0.2 rad of the grasp (the fingers still), configurations per second,
  beside the sweep without them.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any

import numpy as np
import pinocchio as pin
from scipy.spatial import ConvexHull

import robots
import statics
from benchmarks.report import (
    TIMING_HEADER,
    Rendered,
    Target,
    doc_body,
    format_time,
    measured_dict,
    measured_from_dict,
    table,
    timing_cells,
)
from benchmarks.timing import FULL, QUICK, Method, time_methods
from statics.manipulator.budget import steps
from statics.manipulator.sweep import finger_coordinates

TITLE = "9. Wrench capacity"
ARMS = ("panda_payload", "ur5_tool")
EXAMPLES = "robots/specs/examples/"
HAND = "ur5_allegro"
SWEEP_ROBOTS = ("ur5_allegro", "so101")
#: Targets: the force polytope no slower than pycapacity's; 100 extents within 10 ms;
#: both margins within 50 ms; a sweep with the margins at 500 configurations/s.
POLYTOPE_RATIO, SUPPORT_S, MARGINS_S, SWEEP_RATE = 1.0, 10e-3, 50e-3, 500.0


def arm_configurations(assembly: robots.Assembly, count: int, seed: int = 0) -> np.ndarray:
    """``count`` configurations with the arm's joints drawn within their limits."""
    model, rng = assembly.model, np.random.default_rng(seed)
    Q = np.tile(assembly.q_grasp, (count, 1))
    arm = [model.joints[j].idx_q for j in range(1, model.njoints) if "finger" not in model.names[j]]
    low, high = model.lowerPositionLimit[arm], model.upperPositionLimit[arm]
    Q[:, arm] = rng.uniform(np.maximum(low, -np.pi), np.minimum(high, np.pi), (count, len(arm)))
    return Q


def pycapacity_polytope(assembly: robots.Assembly, frame: int, q: np.ndarray) -> np.ndarray:
    """The pycapacity user's script: Pinocchio's Jacobian and gravity, then the polytope
    of the forces the arm applies; its vertices (n, 3)."""
    import pycapacity.robot

    model, data = assembly.model, assembly.model.createData()
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    J = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)[:3]
    g = pin.computeGeneralizedGravity(model, data, q)
    limits = np.asarray(assembly.effort_limits, dtype=float)
    return np.asarray(pycapacity.robot.force_polytope(J, limits, -limits, g).vertices).T


def polytope_error(ours: np.ndarray, theirs: np.ndarray) -> float:
    """The larger of the relative volume difference and each vertex set's largest
    distance outside the other's hull (relative to pycapacity's largest vertex)."""
    scale = float(np.abs(theirs).max())
    outside = 0.0
    for a, b in ((ours, -theirs), (-theirs, ours)):
        hull = ConvexHull(b)
        outside = max(outside, float((a @ hull.equations[:, :3].T + hull.equations[:, 3]).max()))
    volumes = ConvexHull(ours).volume, ConvexHull(theirs).volume
    return max(abs(volumes[0] / volumes[1] - 1.0), outside / scale)


def measure_arm(name: str, quick: bool) -> dict[str, Any]:
    """The two force polytopes of one arm, checked equal, then timed interleaved."""
    assembly = robots.load(f"{EXAMPLES}{name}.toml")
    Q = arm_configurations(assembly, 4 if quick else 20)
    frame = assembly.place_object(Q[0]).contacts[0].frame_id
    theirs = [pycapacity_polytope(assembly, frame, q) for q in Q]

    def ours(q: np.ndarray) -> statics.Polytope:
        return statics.force_polytope(assembly, q, model="rigid", object_mass=0.0)

    methods = [
        Method("statics.force_polytope", ours, lambda p, i: polytope_error(p.vertices, theirs[i])),
        Method(
            "pycapacity (Pinocchio + force_polytope)",
            lambda q: pycapacity_polytope(assembly, frame, q),
            lambda v, i: polytope_error(-v, theirs[i]),
        ),
    ]
    measured = time_methods(methods, list(Q), 1e-6, QUICK if quick else FULL, f"{name}: ")
    return {"configurations": len(Q), "methods": [measured_dict(m) for m in measured]}


def measure_hand(quick: bool) -> dict[str, Any]:
    """Extents along 100 directions, and the whole wrench capacity, on the hand."""
    assembly = robots.load(HAND)
    q = assembly.q_grasp
    capacity = statics.wrench_capacity(assembly, q)
    directions = np.random.default_rng(0).normal(size=(100, 6))
    rounds = 3 if quick else 20
    support, total, margins = [], [], []
    for _ in range(rounds):
        start = time.perf_counter()
        capacity.support(directions)
        support.append(time.perf_counter() - start)
        start = time.perf_counter()
        found = statics.wrench_capacity(assembly, q)
        total.append(time.perf_counter() - start)
        margins.append(found.timings["margins"])
    return {
        "support_s": support,
        "wrench_capacity_s": total,
        "margins_s": margins,
        "force_margin_n": found.force_margin.value,
        "torque_margin_n_m": found.torque_margin.value,
    }


def sweep_configurations(assembly: robots.Assembly, count: int) -> np.ndarray:
    """Arm poses within 0.2 rad of the grasp, the fingers still."""
    held = assembly.place_object(assembly.q_grasp)
    frames = steps.contact_frames(assembly.model, held, statics.BudgetOptions())
    fingers = set(finger_coordinates(assembly.model, frames).tolist())
    arm = [i for i in range(assembly.model.nq) if i not in fingers]
    Q = np.tile(assembly.q_grasp, (count, 1))
    Q[:, arm] += np.random.default_rng(1).uniform(-0.2, 0.2, (count, len(arm)))
    return np.clip(Q, assembly.model.lowerPositionLimit, assembly.model.upperPositionLimit)


def measure_sweeps(quick: bool) -> dict[str, Any]:
    """Configurations per second with and without the margins (best of the runs)."""
    found: dict[str, Any] = {}
    for name in SWEEP_ROBOTS:
        assembly = robots.load(name)
        n = 20 if quick else 400
        Q = sweep_configurations(assembly, n)
        rates: dict[str, list[float]] = {"plain": [], "margins": []}
        for _ in range(1 if quick else 3):
            for key, margins in (("plain", False), ("margins", True)):
                start = time.perf_counter()
                statics.sweep(assembly, Q, wrench_margin=margins)
                rates[key].append(n / (time.perf_counter() - start))
        found[name] = {"configurations": n, **{k: max(v) for k, v in rates.items()}}
    return found


def measure(quick: bool) -> dict[str, Any]:
    """Every part of the module docstring."""
    return {
        "arms": {name: measure_arm(name, quick) for name in ARMS},
        "hand": measure_hand(quick),
        "sweeps": measure_sweeps(quick),
    }


def render(data: Mapping[str, Any]) -> Rendered:
    """The polytope table, the hand's times and the sweep rates, with their targets."""
    text, targets = doc_body(__doc__), []
    rows = []
    for name, arm in data["arms"].items():
        measured = [measured_from_dict(m) for m in arm["methods"]]
        for m in measured:
            rows.append([name, m.name, *timing_cells(m)])
        ratio = measured[0].timing.median / measured[1].timing.median
        targets.append(
            Target.at_most(f"force polytope, {name}: ours / pycapacity", ratio, POLYTOPE_RATIO)
        )
    text += "\n" + table(["arm", "method", *TIMING_HEADER], rows)
    hand = data["hand"]
    support, total, margins = (
        float(np.median(hand[k])) for k in ("support_s", "wrench_capacity_s", "margins_s")
    )
    text += "\n" + table(
        [f"{HAND}", "median"],
        [
            ["support, 100 directions", format_time(support)],
            ["wrench_capacity (set-up, 12 axes, both margins)", format_time(total)],
            ["its margins", format_time(margins)],
        ],
    )
    text += (
        f"\nForce margin {hand['force_margin_n']:.4g} N, torque margin "
        f"{hand['torque_margin_n_m']:.4g} N m.\n"
    )
    targets.append(
        Target(
            f"support over 100 directions, {HAND}",
            f"<= {format_time(SUPPORT_S)}",
            format_time(support),
            support <= SUPPORT_S,
            "each direction is one LP; their optima seldom recur",
        )
    )
    targets.append(
        Target(
            f"both margins, {HAND}",
            f"<= {format_time(MARGINS_S)}",
            format_time(total),
            total <= MARGINS_S,
            f"the whole wrench_capacity call; its margins {format_time(margins)}",
        )
    )
    rows = []
    for name, s in data["sweeps"].items():
        rows.append([name, str(s["configurations"]), f"{s['plain']:.0f}", f"{s['margins']:.0f}"])
    text += "\n" + table(["robot", "configurations", "sweep /s", "with margins /s"], rows)
    rate = data["sweeps"][SWEEP_ROBOTS[0]]["margins"]
    targets.append(
        Target(
            f"sweep(..., wrench_margin=True), {SWEEP_ROBOTS[0]}, one core",
            f">= {SWEEP_RATE:g}/s",
            f"{rate:.0f}/s",
            rate >= SWEEP_RATE,
            "two searches of some 20 LPs per configuration",
        )
    )
    return Rendered(text, targets)
