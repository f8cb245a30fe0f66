"""5. Scaling: contact-force QP time against the number of contacts and of cone edges.

The min-norm problem of benchmark 1 (same grasps, wrenches and answer check),
re-solved per wrench, for the re-solving methods and the fastest
single-solve alternative (DAQP). The dense and sparse PIQP curves show where
ours switches from one to the other (more than
``statics.analysis.forces.SPARSE_ABOVE_DIM`` force components).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from benchmarks.contact_qp import (
    CVXPY_RESOLVE,
    OURS,
    PIQP_DENSE,
    PIQP_LIFTED,
    PIQP_SPARSE,
    QPSOLVERS_DAQP,
    SizeResult,
    measure_size,
)
from benchmarks.report import Plot, Rendered, doc_body, spread, table
from benchmarks.timing import FULL, QUICK

TITLE = "5. Scaling"
NAMES = [OURS, PIQP_DENSE, PIQP_SPARSE, PIQP_LIFTED, CVXPY_RESOLVE, QPSOLVERS_DAQP]
#: The quantity varied -> (x-axis label, sizes (k, n) of the full run, of the quick run).
SWEEPS = {
    "contacts": (
        "soft fingers k (8 edges)",
        [(k, 8) for k in (2, 3, 4, 6, 8, 12, 16)],
        [(2, 8), (4, 8)],
    ),
    "edges": (
        "cone edges n (16 soft fingers)",
        [(16, n) for n in (4, 8, 16, 32, 64)],
        [(4, 4), (4, 8)],
    ),
}


def sweep_table(results: list[SizeResult]) -> str:
    """Median (min to max) per method (columns) and size (rows)."""
    rows = [
        [
            f"{r.contacts} x {r.edges}",
            "sparse" if r.sparse else "dense",
            *(spread(m.timing) for m in r.measured),
        ]
        for r in results
    ]
    return table(["k x n", "ours' form", *NAMES], rows)


def measure(quick: bool) -> dict[str, Any]:
    """Both sweeps: every size's methods."""
    repeats = QUICK if quick else FULL
    return {
        name: [
            measure_size(k, n, NAMES, 8, repeats).as_dict() for k, n in (small if quick else full)
        ]
        for name, (_, full, small) in SWEEPS.items()
    }


def render(data: Mapping[str, Any]) -> Rendered:
    """Both sweeps, a table and a log-log plot each."""
    sections, plots = [doc_body(__doc__)], []
    for name, (label, _, _) in SWEEPS.items():
        results = [SizeResult.from_dict(size) for size in data[name]]
        x = [getattr(r, name) for r in results]
        curves = {n: (x, [r.median(n) for r in results]) for n in NAMES}
        plots.append(Plot(f"scaling_{name}.png", f"Contact-force QP vs {label}", label, curves))
        sections.append(f"### Against {label}\n\n{sweep_table(results)}")
    return Rendered("\n".join(sections), plots=plots)
