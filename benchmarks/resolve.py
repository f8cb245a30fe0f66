"""2. Re-solve throughput: many wrenches on one grasp (4 soft fingers, 8 edges), and batches.

Every method solves every wrench once, in order, in 20 chunks with the
methods taking turns; the answers to the first 50 wrenches are checked
against ours (as in benchmark 1) before. ``ours, solve_many`` times one call
on the whole batch. ``ours (DAQP)`` is ours with ``solver="daqp"``.

Batch throughput: ``solve_many`` (certified active sets, the rest by PIQP) against
the per-wrench loop ``[solver.solve(w) for w in W]`` (what ``solve_many`` was),
on random loads and on a smooth sequence (``problems.smooth_wrenches``), at
4 x 8 and 16 x 32; each batch starts with an empty cache (a new solver), and
its answers are checked against the loop's before timing. One run each;
``hit rate`` is the fraction answered by a certified active set.
"""

from __future__ import annotations

import gc
import time
from collections.abc import Mapping
from typing import Any

import numpy as np

from benchmarks import problems
from benchmarks.contact_qp import (
    CVXPY_RESOLVE,
    METHODS,
    OURS,
    PIQP_DENSE,
    PIQP_SPARSE,
    QPSOLVERS_DAQP,
    TOLERANCE,
    Reference,
)
from benchmarks.report import (
    Rendered,
    Target,
    doc_body,
    format_time,
    measured_dict,
    measured_from_dict,
    table,
)
from benchmarks.timing import (
    AnswerMismatch,
    Measured,
    Method,
    Timing,
    check,
    once_each,
    time_interleaved,
)
from statics import ContactForceSolver

TITLE = "2. Re-solve throughput"
CONTACTS, EDGES = 4, 8
#: Wrenches whose answers are checked before timing.
CHECKED = 50
#: The wrenches are solved in this many chunks, the methods taking turns.
ROUNDS = 20


def measure(quick: bool) -> dict[str, Any]:
    """Throughput of the re-solving methods over 10,000 wrenches (quick: 200), and the
    batches."""
    count = 200 if quick else 10_000
    grasp = problems.soft_grasp(CONTACTS)
    W = problems.wrenches(count, seed=2)
    checked = min(CHECKED, count)
    reference = Reference.solve(grasp, EDGES, W[:checked])
    solver = ContactForceSolver(grasp, edges=EDGES)
    bare = PIQP_SPARSE if solver.sparse else PIQP_DENSE
    daqp_solver = ContactForceSolver(grasp, edges=EDGES, solver="daqp")
    loop = [
        Method(name, METHODS[name][0](grasp, EDGES), reference.force_error)
        for name in (OURS, bare, CVXPY_RESOLVE, QPSOLVERS_DAQP)
    ]
    loop.append(
        Method(
            "ours (DAQP), re-solve", lambda w: daqp_solver.solve(w).forces, reference.force_error
        )
    )
    batch = Method(
        "ours, solve_many (one call)",
        lambda batch_W: solver.solve_many(batch_W).forces,
        lambda forces, _: max(reference.force_error(f, i) for i, f in enumerate(forces)),
    )
    errors = [check(m, W[:checked], TOLERANCE) for m in loop]
    errors.append(check(batch, [W[:checked]], TOLERANCE))
    timings = time_interleaved(loop, W, once_each(count, ROUNDS))
    timings += time_interleaved([batch], [W], once_each(1, 1))
    measured = [Measured(m.name, t, e) for m, t, e in zip([*loop, batch], timings, errors)]
    return {
        "batch": batch_throughput(quick),
        "wrenches": count,
        "contacts": CONTACTS,
        "edges": EDGES,
        "methods": [{"solves_per_s": count / m.timing.total, **measured_dict(m)} for m in measured],
    }


def render(data: Mapping[str, Any]) -> Rendered:
    """The per-wrench table and the batch table."""
    count = data["wrenches"]
    measured = [measured_from_dict(m) for m in data["methods"]]
    ours_total = measured[0].timing.total
    rows = [
        [
            m.name,
            format_time(m.timing.total),
            f"{count / m.timing.total:,.0f}",
            *per_call_cells(m.timing),
            f"{m.error:.1e}",
            f"{m.timing.total / ours_total:.2f}x",
        ]
        for m in measured
    ]
    header = ["method", "total", "solves/s", "median", "min", "max", "error", "time / ours"]
    batch_rows = [
        [
            f"{b['contacts']} x {b['edges']}",
            b["sequence"],
            f"{b['wrenches']:,}",
            f"{b['loop_per_s']:,.0f}",
            f"{b['batch_per_s']:,.0f}",
            f"{b['batch_per_s'] / b['loop_per_s']:.1f}x",
            f"{b['hit_rate']:.3f}",
        ]
        for b in data["batch"]
    ]
    batch_header = [
        "k x n",
        "sequence",
        "wrenches",
        "loop /s",
        "solve_many /s",
        "ratio",
        "hit rate",
    ]
    text = (
        f"{doc_body(__doc__)}\n{count:,} wrenches.\n\n{table(header, rows)}\n"
        f"### Batch throughput\n\n{table(batch_header, batch_rows)}"
    )
    return Rendered(text, batch_targets(data["batch"]))


def batch_targets(batches: list[dict[str, Any]]) -> list[Target]:
    """``solve_many``: at least 100,000 random wrenches/s at 4 x 8; at 16 x 32, at least 5x
    the loop on the smooth sequence and never slower than it on random wrenches."""
    found = {(b["contacts"], b["edges"], b["sequence"]): b for b in batches}
    targets = []
    if (4, 8, "random") in found:
        rate = found[4, 8, "random"]["batch_per_s"]
        targets.append(
            Target(
                "solve_many, 4 x 8, random wrenches (certified batch)",
                ">= 100,000 wrenches/s",
                f"{rate:,.0f} wrenches/s",
                rate >= 100_000,
                f"hit rate {found[4, 8, 'random']['hit_rate']:.3f}",
            )
        )
    for sequence, goal in (("smooth", 5.0), ("random", 1.0)):
        if (16, 32, sequence) in found:
            b = found[16, 32, sequence]
            targets.append(
                Target.at_least(
                    f"solve_many / per-wrench loop, 16 x 32, {sequence} wrenches",
                    b["batch_per_s"] / b["loop_per_s"],
                    goal,
                    f"hit rate {b['hit_rate']:.3f}",
                )
            )
    return targets


def per_call_cells(timing: Timing) -> list[str]:
    """Median, min and max per call; dashes for a single call on the whole batch."""
    if timing.repeats == 1:
        return ["-"] * 3
    return [format_time(timing.median), format_time(timing.min), format_time(timing.max)]


#: Batch sizes: (contacts, edges) -> wrenches per sequence (full run, quick run).
BATCH_SIZES = {(4, 8): (100_000, 500), (16, 32): (2_000, 40)}


def batch_throughput(quick: bool) -> list[dict[str, Any]]:
    """solve_many against the per-wrench loop, per size and sequence."""
    data = []
    for (k, n), (full, small) in BATCH_SIZES.items():
        grasp = problems.soft_grasp(k)
        count = small if quick else full
        for name, W in (
            ("random", problems.wrenches(count, seed=3)),
            ("smooth", problems.smooth_wrenches(count)),
        ):
            loop_solver, batch_solver = (ContactForceSolver(grasp, edges=n) for _ in range(2))
            start = time.perf_counter()
            loop = [loop_solver.solve(w) for w in W]
            loop_s = time.perf_counter() - start
            # Only the loop's answers are kept: its N result objects, left alive, would
            # slow solve_many's garbage collections (1.7x at N = 100,000).
            forces, statuses = np.array([r.forces for r in loop]), [r.status for r in loop]
            del loop
            gc.collect()
            start = time.perf_counter()
            batch = batch_solver.solve_many(W)
            batch_s = time.perf_counter() - start
            scale = np.maximum(1.0, np.abs(forces).max(axis=1))
            error = float((np.abs(batch.forces - forces).max(axis=1) / scale).max())
            if not error <= TOLERANCE or list(batch.status) != statuses:
                raise AnswerMismatch(f"solve_many {k} x {n} {name}: error {error:.1e}")
            data.append(
                {
                    "contacts": k,
                    "edges": n,
                    "sequence": name,
                    "wrenches": count,
                    "loop_per_s": count / loop_s,
                    "batch_per_s": count / batch_s,
                    "hit_rate": batch.hit_rate,
                    "error": error,
                }
            )
    return data
