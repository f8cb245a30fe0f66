"""What a benchmark hands back and how it is written.

Each benchmark module has a ``TITLE``, ``measure(quick) -> data`` (plain JSON-ready
numbers: dicts, lists, strings, floats) and ``render(data) -> Rendered`` (markdown,
targets, plots). :class:`Report` joins them; ``<name>.json`` keeps the data, so that a
run can be rendered again from its JSON (``python -m benchmarks --render DIR``).
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from benchmarks.timing import Measured, Timing


@dataclass(frozen=True)
class Target:
    """A target of the benchmarks issue, this run's value, whether it is met, and why."""

    name: str
    goal: str
    value: str
    met: bool
    note: str = ""

    @classmethod
    def at_least(cls, name: str, ratio: float, goal: float, note: str = "") -> Target:
        """A ratio that must reach ``goal``."""
        return cls(name, f">= {goal:g}x", f"{ratio:.2f}x", ratio >= goal, note)

    @classmethod
    def at_most(cls, name: str, ratio: float, goal: float, note: str = "") -> Target:
        """A ratio that must not exceed ``goal``."""
        return cls(name, f"<= {goal:g}x", f"{ratio:.2f}x", ratio <= goal, note)


@dataclass(frozen=True)
class Plot:
    """Log-log curves of median time [s] against a size, one per method."""

    file: str
    title: str
    xlabel: str
    curves: Mapping[str, tuple[Sequence[float], Sequence[float]]]


@dataclass(frozen=True)
class Rendered:
    """What ``render(data)`` makes of a benchmark's data: markdown body, targets, plots."""

    text: str
    targets: list[Target] = field(default_factory=list)
    plots: list[Plot] = field(default_factory=list)


@dataclass
class Report:
    """One benchmark's results.

    Attributes:
        name: file stem of its outputs (``results/<name>.md``, ``.json``).
        title: heading.
        text: markdown body (method notes and tables).
        data: JSON-ready numbers (what ``measure`` returned).
        targets: the issue's targets this benchmark measures.
        plots: curves to draw, one PNG each in the output folder.
    """

    name: str
    title: str
    text: str = ""
    data: dict[str, Any] = field(default_factory=dict)
    targets: list[Target] = field(default_factory=list)
    plots: list[Plot] = field(default_factory=list)

    @classmethod
    def of(cls, name: str, title: str, data: dict[str, Any], rendered: Rendered) -> Report:
        """The report of ``data`` as ``rendered``."""
        return cls(name, title, rendered.text, data, rendered.targets, rendered.plots)

    def markdown(self, plot_prefix: str = "") -> str:
        """Heading, body and plots; plot paths are prefixed with ``plot_prefix``."""
        images = "".join(f"\n![{p.title}]({plot_prefix}{p.file})\n" for p in self.plots)
        return f"## {self.title}\n\n{self.text.strip()}\n{images}"

    def write(self, out: Path) -> None:
        """``<name>.md``, ``<name>.json`` and the plots, in ``out``."""
        (out / f"{self.name}.md").write_text(self.markdown())
        document = {
            "name": self.name,
            "title": self.title,
            "targets": [asdict(t) for t in self.targets],
            "data": self.data,
        }
        (out / f"{self.name}.json").write_text(json.dumps(document, indent=1) + "\n")
        for plot in self.plots:
            draw(plot, out / plot.file)


def doc_body(doc: str | None) -> str:
    """A module docstring without its summary line: the benchmark's notes."""
    return (doc or "").split("\n\n", 1)[-1].strip() + "\n"


def format_time(seconds: float) -> str:
    """``51.2 us``, ``1.20 ms`` or ``3.40 s``."""
    if seconds < 1e-3:
        return f"{seconds * 1e6:.1f} us"
    if seconds < 1.0:
        return f"{seconds * 1e3:.2f} ms"
    return f"{seconds:.2f} s"


def spread(timing: Timing) -> str:
    """``median (min to max)``."""
    return f"{format_time(timing.median)} ({format_time(timing.min)} to {format_time(timing.max)})"


def table(header: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    """A markdown table."""
    lines = [header, ["---"] * len(header), *rows]
    return "\n".join("| " + " | ".join(str(c) for c in line) + " |" for line in lines) + "\n"


def timing_cells(measured: Measured) -> list[str]:
    """Median, min, max, repeats and answer error of a measured method."""
    t = measured.timing
    return [
        format_time(t.median),
        format_time(t.min),
        format_time(t.max),
        str(t.repeats),
        f"{measured.error:.1e}",
    ]


TIMING_HEADER = ["median", "min", "max", "repeats", "error"]


def measured_dict(measured: Measured) -> dict[str, Any]:
    """JSON-ready timing and error of a measured method."""
    return {"name": measured.name, "error": measured.error, **measured.timing.as_dict()}


def measured_from_dict(data: Mapping[str, Any]) -> Measured:
    """The :class:`Measured` that :func:`measured_dict` wrote."""
    timing = Timing(*(data[f] for f in ("median", "min", "max", "total", "repeats")))
    return Measured(data["name"], timing, data["error"])


def json_ready(data: Any) -> Any:
    """``data`` as it reads back from JSON (tuples become lists, numpy scalars floats):
    what ``render`` gets, in a run as from a file."""
    return json.loads(json.dumps(data, default=_number))


def _number(value: Any) -> Any:
    """numpy scalars and arrays for :func:`json.dumps`."""
    if hasattr(value, "tolist"):
        return value.tolist()
    raise TypeError(f"not JSON-ready: {type(value).__name__}")


def draw(plot: Plot, path: Path) -> None:
    """Draw ``plot`` to a PNG file."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for label, (x, y) in plot.curves.items():
        ax.loglog(x, [1e6 * v for v in y], marker="o", label=label)
    sizes = sorted({v for x, _ in plot.curves.values() for v in x})
    ax.xaxis.set_minor_locator(matplotlib.ticker.NullLocator())
    ax.set_xticks(sizes, [f"{v:g}" for v in sizes])
    ax.set_xlabel(plot.xlabel)
    ax.set_ylabel("median time per solve [us]")
    ax.set_title(plot.title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
