"""Run the benchmarks and write their tables, data and plots.

    python -m benchmarks                 full run: out/benchmarks-full/ (nothing tracked changes)
    python -m benchmarks --update-results  full run: benchmarks/results/ and benchmarks/RESULTS.md
    python -m benchmarks --quick         seconds (CI): small sizes, few repeats, out/benchmarks/
    python -m benchmarks --only budget   some benchmarks only (no RESULTS.md summary)
    python -m benchmarks --render DIR    the markdown, plots and RESULTS.md of DIR's JSON again

Each benchmark measures (``measure(quick)``: plain data, written to ``<name>.json``)
and renders that data (``render(data)``: markdown, targets, plots); a run's JSON can
be rendered again without measuring. A method whose answers differ from the
reference stops the run with :class:`benchmarks.timing.AnswerMismatch` (exit status
1). Targets that are not met are reported, not raised.
"""

from __future__ import annotations

import argparse
import datetime
import importlib
import importlib.metadata
import json
import os
import platform
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from benchmarks.report import Report, json_ready, table

BENCHMARKS = (
    "contact_qp",
    "resolve",
    "quality",
    "budget",
    "scaling",
    "sim",
    "sweep",
    "lp_search",
    "capacity",
    "exact",
)
HERE = Path(__file__).resolve().parent
#: Where the full run writes, and where the quick run does (ignored by git).
RESULTS_OUT = HERE / "results"  # tracked: written only with --update-results
FULL_OUT, QUICK_OUT = HERE.parent / "out" / "benchmarks-full", HERE.parent / "out" / "benchmarks"
PACKAGES = (
    "numpy",
    "scipy",
    "pin",
    "piqp",
    "clarabel",
    "cvxpy",
    "qpsolvers",
    "daqp",
    "quadprog",
    "matplotlib",
    "mujoco",
    "drake",
    "pycapacity",
)
#: The run's environment, beside the benchmarks' JSON files (for ``--render``).
RUN_FILE = "run.json"


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo`` on Linux)."""
    try:
        lines = Path("/proc/cpuinfo").read_text().splitlines()
    except OSError:
        return platform.processor() or platform.machine()
    models = (ln.split(":", 1)[1].strip() for ln in lines if ln.startswith("model name"))
    return next(models, platform.machine())


def version(package: str) -> str:
    """The installed version of ``package``, or ``not installed``."""
    try:
        return importlib.metadata.version(package)
    except importlib.metadata.PackageNotFoundError:
        return "not installed"


def environment(
    started: datetime.datetime, seconds: float, quick: bool, update: bool
) -> dict[str, Any]:
    """Date, command, machine, package versions, run time and load average."""
    command = "python -m benchmarks" + (" --quick" if quick else "")
    return {
        "date": f"{started:%a %b %d %H:%M:%S UTC %Y}",
        "command": command + (" --update-results" if update else ""),
        "seconds": seconds,
        "cores": len(os.sched_getaffinity(0)),
        "cpu": cpu_model(),
        "system": f"{platform.system()} {platform.release()}",
        "python": platform.python_version(),
        "packages": {p: version(p) for p in PACKAGES},
        "load_average": os.getloadavg()[0],
    }


def environment_markdown(env: Mapping[str, Any]) -> str:
    """The environment of a run, in markdown."""
    versions = ", ".join(f"{p} {v}" for p, v in env["packages"].items())
    return (
        f"- date (`date -u`): {env['date']}\n"
        f"- command: `{env['command']}` ({env['seconds']:.0f} s)\n"
        f"- machine: {env['cores']} cores (`nproc`), {env['cpu']}, {env['system']}, "
        f"Python {env['python']}; load average {env['load_average']:.2f} at the end "
        "(`os.getloadavg`)\n"
        f"- packages: {versions}\n"
        "- times are per-call wall times (medians, minima, maxima); the methods of one table "
        "are timed in interleaved rounds, so ratios within a table come from the same run "
        "and the same load\n"
    )


def summary(reports: Sequence[Report], header: str, plot_prefix: str) -> str:
    """RESULTS.md: the environment, every target, every report."""
    targets = [
        [t.name, t.goal, t.value, "met" if t.met else "**not met**", t.note]
        for r in reports
        for t in r.targets
    ]
    return "\n".join(
        [
            "# Benchmark results\n",
            header,
            "## Targets\n",
            table(["target", "goal", "this run", "", "note"], targets),
            *(r.markdown(plot_prefix) for r in reports),
        ]
    )


def parse(argv: Sequence[str] | None) -> Any:
    """The command line's arguments."""
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--quick", action="store_true", help="small sizes, few repeats (CI)")
    parser.add_argument("--only", nargs="+", choices=BENCHMARKS, help="run only these")
    parser.add_argument("--out", type=Path, help="output folder (default depends on --quick)")
    parser.add_argument(
        "--update-results",
        action="store_true",
        help="full run into the tracked benchmarks/results/ and benchmarks/RESULTS.md",
    )
    parser.add_argument(
        "--render",
        type=Path,
        metavar="DIR",
        help="render DIR's JSON files again (markdown, plots, RESULTS.md); measures nothing",
    )
    args = parser.parse_args(argv)
    if args.update_results and (args.quick or args.out or args.only or args.render):
        parser.error(
            "--update-results is a full run of every benchmark: no --quick, --out, --only, --render"
        )
    if args.render and (args.quick or args.out or args.only):
        parser.error("--render reads a finished run: no --quick, --out, --only")
    return args


def rendered(name: str, data: dict[str, Any]) -> Report:
    """The report of benchmark ``name`` from its (JSON-ready) data."""
    module = importlib.import_module(f"benchmarks.{name}")
    return Report.of(name, module.TITLE, data, module.render(data))


def write_summary(reports: Sequence[Report], out: Path, env: Mapping[str, Any]) -> Path:
    """RESULTS.md of a run of every benchmark (in the package folder for the tracked
    results, else in ``out``)."""
    path = HERE / "RESULTS.md" if out.resolve() == RESULTS_OUT else out / "RESULTS.md"
    prefix = os.path.relpath(out, path.parent) + "/"
    path.write_text(summary(reports, environment_markdown(env), "" if prefix == "./" else prefix))
    return path


def render_again(folder: Path) -> int:
    """Markdown, plots and (when every benchmark and the run file are there) RESULTS.md
    from the JSON files of ``folder``."""
    reports = []
    for name in BENCHMARKS:
        path = folder / f"{name}.json"
        if path.exists():
            reports.append(rendered(name, json.loads(path.read_text())["data"]))
            reports[-1].write(folder)
            print(f"{name} -> {folder / name}.md")
    run_file = folder / RUN_FILE
    if len(reports) == len(BENCHMARKS) and run_file.exists():
        print(f"summary -> {write_summary(reports, folder, json.loads(run_file.read_text()))}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmarks (all, or ``--only`` some) and write the results."""
    args = parse(argv)
    if args.render:
        return render_again(args.render)
    out = (
        RESULTS_OUT if args.update_results else args.out or (QUICK_OUT if args.quick else FULL_OUT)
    )
    out.mkdir(parents=True, exist_ok=True)
    started, start = datetime.datetime.now(datetime.timezone.utc), time.perf_counter()
    reports = []
    for name in args.only or BENCHMARKS:
        t = time.perf_counter()
        data = json_ready(importlib.import_module(f"benchmarks.{name}").measure(args.quick))
        report = rendered(name, data)
        report.write(out)
        reports.append(report)
        print(f"{name}: {time.perf_counter() - t:.1f} s -> {out / name}.md")
        for target in report.targets:
            verdict = "met" if target.met else "NOT MET"
            print(f"  {target.name}: {target.value} (goal {target.goal}) {verdict}")
    if args.only is None:
        seconds = time.perf_counter() - start
        env = environment(started, seconds, args.quick, args.update_results)
        (out / RUN_FILE).write_text(json.dumps(env, indent=1) + "\n")
        print(f"summary -> {write_summary(reports, out, env)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
