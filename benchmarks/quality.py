"""3. Force closure and Ferrari-Canny epsilon (L1) of many grasps.

Random grasps of 4 soft fingers on a 5 cm sphere (inward normals tilted at
random, so some are not in force closure), 8-edge inner cones, torques
divided by the largest contact distance. Methods:

- ours, batch: ``statics.analysis.quality.evaluate_grasps`` on all grasps at once;
- ours, per grasp: ``statics.analysis.closure.force_closure`` and
  ``statics.analysis.quality.ferrari_canny(norm="L1")`` on each ``Grasp``;
- one qhull hull, per grasp: ``scipy.spatial.ConvexHull`` of all 64 primitive
  wrenches without pre-merging ('Q0', qhull's default merging if a point ends
  up outside a facet); epsilon is the smallest facet offset, closure when it
  is positive and the rank is 6;
- Dex-Net's approach, per grasp: the distance from the origin to the hull of
  the primitive wrenches by a QP (closure when it is 0 and the rank is 6),
  then qhull (``scipy.spatial.ConvexHull``) and a QP per facet for its
  distance to the origin; epsilon is the smallest. The QPs use quadprog
  (Dex-Net uses cvxopt; quadprog is faster on these 6-variable problems).

Answer check: the closure verdicts must be equal and the epsilons within
1e-7 N of ours, batch. Throughput is grasps per second over
the whole set.

Memory: the peak of the memory allocated while ``evaluate_grasps`` runs
(``tracemalloc``, which sees numpy's arrays), the input arrays not counted
(given beside it). Peak memory comes from the batch arrays (built in chunks
of ``BATCH_CHUNK`` grasps) and the results, not from the search, which settles
ranks, proofs of no force closure and starts for ``SEARCH_BLOCK`` grasps at a
time and keeps one hull at a time; so N = 10^5 and 10^6 are measured on grasps
the search settles at once (all four contacts at one point: rank 4), and the
same count of random grasps is checked to peak alike.
"""

from __future__ import annotations

import os
import tracemalloc
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import quadprog
from scipy.spatial import ConvexHull, QhullError

from benchmarks.problems import GAMMA, MU, RADIUS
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
from benchmarks.timing import QUICK, Method, Repeats, time_methods
from statics import Grasp
from statics.analysis.closure import force_closure
from statics.analysis.quality import (
    BATCH_CHUNK,
    EPSILON_TOLERANCE,
    HULL_TOLERANCE,
    evaluate_grasps,
    ferrari_canny,
)

TITLE = "3. Force closure and epsilon L1"
CONTACTS, EDGES = 4, 8
#: Largest epsilon difference allowed [N].
TOLERANCE = 1e-7
#: Regularisation of the facet QPs (Dex-Net's ``wrench_regularizer``).
REGULARIZER = 1e-10
#: Each method runs on the whole set: the answer check, then a few timed runs.
FULL_REPEATS = Repeats(warmup=0, budget_s=2.0, min_repeats=3, max_repeats=20, rounds=1)


@dataclass(frozen=True)
class GraspSet:
    """N grasps: contact points (N, k, 3) [m] and inward normals (N, k, 3)."""

    points: np.ndarray
    normals: np.ndarray

    @classmethod
    def random(cls, count: int, seed: int = 3) -> GraspSet:
        """Points uniform on the sphere, normals inward and tilted by about 20 degrees."""
        rng = np.random.default_rng(seed)
        u = rng.normal(size=(count, CONTACTS, 3))
        u /= np.linalg.norm(u, axis=-1, keepdims=True)
        normals = -u + 0.35 * rng.normal(size=u.shape)
        return cls(RADIUS * u, normals / np.linalg.norm(normals, axis=-1, keepdims=True))

    def grasps(self) -> list[Grasp]:
        """Each grasp as a ``statics.Grasp``."""
        return [
            Grasp.from_points_normals(p, n, model="soft", mu=MU, gamma=GAMMA)
            for p, n in zip(self.points, self.normals)
        ]


Answer = tuple[np.ndarray, np.ndarray]  # closure verdicts (N,), epsilons (N,) [N]


def ours_batch(grasps: GraspSet) -> Answer:
    """``evaluate_grasps`` on the whole set."""
    q = evaluate_grasps(
        grasps.points, grasps.normals, mu=MU, model="soft", gamma=GAMMA, edges=EDGES
    )
    return np.asarray(q.force_closure, bool), np.asarray(q.epsilon, float)


def ours_per_grasp(grasps: GraspSet) -> Answer:
    """``force_closure`` and ``ferrari_canny`` on each grasp."""
    results = [
        (bool(force_closure(g, edges=EDGES)), ferrari_canny(g, norm="L1", edges=EDGES).value)
        for g in grasps.grasps()
    ]
    closure, epsilon = zip(*results)
    return np.array(closure), np.array(epsilon)


def scaled_wrenches(grasp: Grasp) -> np.ndarray:
    """Primitive wrenches (6, g) with torques divided by the largest contact distance."""
    length = max(np.linalg.norm(c.oMc.translation) for c in grasp.contacts)
    return grasp.primitive_wrenches(EDGES) / np.r_[np.ones(3), np.full(3, length)][:, None]


def full_hull_epsilon(grasp: Grasp) -> tuple[bool, float]:
    """Closure and epsilon L1 of one grasp from one qhull hull of all its wrenches."""
    W = scaled_wrenches(grasp)
    if np.linalg.matrix_rank(W) < 6:
        return False, 0.0
    points = W.T
    try:
        hull = ConvexHull(points, qhull_options="Q0")
    except QhullError:
        hull = ConvexHull(points)
    outside = points @ hull.equations[:, :-1].T + hull.equations[:, -1]
    if outside.max() > HULL_TOLERANCE * max(1.0, np.abs(points).max()):
        hull = ConvexHull(points)
    epsilon = float(-hull.equations[:, -1].max())
    return (True, epsilon) if epsilon > EPSILON_TOLERANCE else (False, 0.0)


def full_hull(grasps: GraspSet) -> Answer:
    """One qhull hull per grasp."""
    closure, epsilon = zip(*(full_hull_epsilon(g) for g in grasps.grasps()))
    return np.array(closure), np.array(epsilon)


def distance_to_hull(V: np.ndarray) -> float:
    """Distance from the origin to ``conv(columns of V)`` (6 x p): ``min |V a|`` over
    ``a >= 0``, ``sum a = 1`` (quadprog)."""
    p = V.shape[1]
    P = V.T @ V + REGULARIZER * np.eye(p)
    constraints = np.hstack([np.ones((p, 1)), np.eye(p)])
    a = quadprog.solve_qp(P, np.zeros(p), constraints, np.r_[1.0, np.zeros(p)], 1)[0]
    return float(np.linalg.norm(V @ a))


def dexnet_epsilon(grasp: Grasp) -> tuple[bool, float]:
    """Closure and epsilon L1 of one grasp, the Dex-Net way (module docstring)."""
    W = scaled_wrenches(grasp)
    if np.linalg.matrix_rank(W) < 6 or distance_to_hull(W) > TOLERANCE:
        return False, 0.0
    hull = ConvexHull(W.T)
    epsilon = min(distance_to_hull(W[:, facet]) for facet in hull.simplices)
    return epsilon > TOLERANCE, epsilon


def dexnet(grasps: GraspSet) -> Answer:
    """Dex-Net's approach on each grasp."""
    closure, epsilon = zip(*(dexnet_epsilon(g) for g in grasps.grasps()))
    return np.array(closure), np.array(epsilon)


def settled_at_once(count: int) -> GraspSet:
    """N grasps with all four contacts at one point, pushing along -z (rank 4)."""
    u = np.zeros((count, CONTACTS, 3))
    u[..., 2] = 1.0
    return GraspSet(RADIUS * u, -u)


def peak_memory(grasps: GraspSet) -> int:
    """Peak bytes allocated while ``evaluate_grasps`` runs (inputs not counted)."""
    tracemalloc.start()
    try:
        ours_batch(grasps)
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def memory_rows(quick: bool) -> list[tuple[str, int, int, int]]:
    """(workload, N, peak bytes, input bytes): random grasps and the same count settled at
    once, then larger counts settled at once."""
    check = 300 if quick else 10_000
    cases = [("random", GraspSet.random(check)), ("settled at once", settled_at_once(check))]
    for count in (10_000,) if quick else (100_000, 1_000_000):
        cases.append(("settled at once", settled_at_once(count)))
    return [
        (name, len(g.points), peak_memory(g), g.points.nbytes + g.normals.nbytes)
        for name, g in cases
    ]


def measure(quick: bool) -> dict[str, Any]:
    """Throughput of the four methods on one set of grasps (quick: 3 grasps), and the
    memory of evaluate_grasps."""
    count = 3 if quick else 200
    grasps = GraspSet.random(count)
    closure_ref, epsilon_ref = ours_batch(grasps)

    def error(answer: Answer, _: int) -> float:
        closure, epsilon = answer
        if not np.array_equal(closure, closure_ref):
            return np.inf
        return float(np.max(np.abs(epsilon - epsilon_ref)))

    methods = [
        Method("ours, evaluate_grasps (batch)", ours_batch, error),
        Method("ours, force_closure + ferrari_canny per grasp", ours_per_grasp, error),
        Method("one qhull hull of all wrenches per grasp", full_hull, error),
        Method("Dex-Net: QP closure, qhull, QP per facet", dexnet, error),
    ]
    measured = time_methods(methods, [grasps], TOLERANCE, QUICK if quick else FULL_REPEATS)
    return {
        "grasps": count,
        "in_force_closure": int(closure_ref.sum()),
        "tolerance": TOLERANCE,
        "cores": len(os.sched_getaffinity(0)),
        "methods": [measured_dict(m) for m in measured],
        "memory": [
            {"grasps": name, "count": n, "peak_bytes": peak, "input_bytes": size}
            for name, n, peak, size in memory_rows(quick)
        ],
    }


def render(data: Mapping[str, Any]) -> Rendered:
    """The throughput and memory tables, the targets."""
    count, in_closure = data["grasps"], data["in_force_closure"]
    measured = [measured_from_dict(m) for m in data["methods"]]
    batch = measured[0].timing.median
    rows = [
        [
            m.name,
            spread(m.timing),
            format_time(m.timing.median / count),
            f"{count / m.timing.median:,.1f}",
            f"{m.error:.1e}",
            f"{m.timing.median / batch:.1f}x",
        ]
        for m in measured
    ]
    header = ["method", "whole set", "per grasp", "grasps/s", "error", "time / batch"]
    memory = [(m["grasps"], m["count"], m["peak_bytes"], m["input_bytes"]) for m in data["memory"]]
    mb = 1e-6
    memory_table = table(
        ["grasps", "N", "peak while evaluating", "inputs", "peak + inputs"],
        [
            [name, f"{n:,}", f"{peak * mb:,.0f} MB", f"{size * mb:,.0f} MB",
             f"{(peak + size) * mb:,.0f} MB"]
            for name, n, peak, size in memory
        ],
    )  # fmt: skip
    text = (
        f"{doc_body(__doc__)}\n{count} grasps, {in_closure} in force closure.\n\n"
        + table(header, rows)
        + f"\nMemory, chunks of {BATCH_CHUNK:,} grasps:\n\n"
        + memory_table
    )
    per_grasp = [format_time(m.timing.median / count) for m in measured]
    rate = count / batch
    largest = memory[-1]
    total_mb = (largest[2] + largest[3]) * mb
    targets = [
        Target(
            "batch closure + epsilon L1 throughput, 4 soft fingers x 8 edges",
            ">= 1,000 grasps/s",
            f"{rate:,.0f} grasps/s",
            rate >= 1000,
            f"on {data['cores']} core(s); {in_closure}/{count} in force closure",
        ),
        Target.at_least(
            "batch closure + epsilon L1 throughput / Dex-Net per-grasp baseline's",
            measured[3].timing.median / batch,
            10,
            f"per grasp: ours batch {per_grasp[0]}, ours one by one {per_grasp[1]}, "
            f"one hull {per_grasp[2]}, Dex-Net {per_grasp[3]}",
        ),
        Target(
            f"evaluate_grasps memory at N = {largest[1]:,} (peak + inputs)",
            "<= 500 MB at N = 10^6",
            f"{total_mb:,.0f} MB",
            total_mb <= 500,
            "settled at once: see the memory table",
        ),
    ]
    return Rendered(text, targets)
