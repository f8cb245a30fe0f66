"""What the commands share: exit codes, output and cluster checks, Dask clients and live
viewers.

Every command's output paths are checked (:func:`check_outputs`) before its work
starts, and every output is written atomically
(:func:`statics.validation.atomic_output`); the cluster flags are checked
(:func:`check_cluster_options`) before any input is read.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import sys
import time
from collections.abc import Callable, Iterator
from typing import Any, TextIO

from statics import distributed
from statics.exceptions import InvalidValueError
from statics.limits import MAX_LOAD
from statics.manipulator.budget import BudgetStatus, CapacityStatus, TorqueBudget
from statics.manipulator.wrench_capacity import WrenchCapacity, WrenchStatus
from statics.pictures.plots import png_path
from statics.validation import as_timeout, output_path, write_atomic

#: Exit status: holds, does not hold, bad input, could not decide.
EXIT_HOLDS, EXIT_DOES_NOT_HOLD, EXIT_BAD_INPUT, EXIT_UNDECIDED = 0, 1, 2, 3
#: The output flags checked before any work.
OUTPUTS = ("json", "html", "out", "plot")
#: The input file flags, which no output may replace.
INPUTS = ("q_file", "grasps")
#: The ``--json`` path that writes the document to stdout (the text report then goes to
#: stderr, so that stdout is the document alone).
STDOUT = "-"


def check_outputs(args: argparse.Namespace) -> None:
    """Refuse unwritable output paths (``--plot`` must name a ``.png``), two outputs on one
    file, an output that would replace an input file, and out-of-range loads, before any
    work starts."""
    seen: dict[str, str] = {}
    inputs = {
        os.path.realpath(getattr(args, name)): name
        for name in INPUTS
        if isinstance(getattr(args, name, None), (str, os.PathLike))
    }
    for option in OUTPUTS:
        path = getattr(args, option, None)
        if path is None or (option == "json" and str(path) == STDOUT):
            continue
        target = (
            png_path(f"--{option}", path) if option == "plot" else output_path(f"--{option}", path)
        )
        real = os.path.realpath(target)
        if real == os.devnull:
            continue
        if real in seen:
            raise InvalidValueError(f"--{option}", str(path), f"a file other than --{seen[real]}'s")
        if real in inputs:
            flag = "--" + inputs[real].replace("_", "-")
            raise InvalidValueError(f"--{option}", str(path), f"a file other than the input {flag}")
        seen[real] = option
    mass = getattr(args, "mass", None)
    if mass is not None and not 0.0 <= mass <= MAX_LOAD:
        raise InvalidValueError("--mass", mass, f"a finite mass in [0, {MAX_LOAD:g}] kg")


def check_cluster_options(args: argparse.Namespace) -> None:
    """Refuse a bad ``--timeout``, ``--workers`` (at most :func:`statics.limits.max_workers`)
    or ``--scheduler`` address, before any input is read or any cluster started."""
    as_timeout("--timeout", args.timeout)
    if args.workers is not None:
        distributed.check_workers("--workers", args.workers)
    if args.scheduler is not None:
        distributed.check_address("--scheduler", args.scheduler)


def exit_status(result: TorqueBudget, stays_held: bool = True) -> int:
    """0 holds (and stays held in simulation), 1 does not, 3 a solver could not decide."""
    if result.status is BudgetStatus.SOLVER_FAILED:
        return EXIT_UNDECIDED
    return EXIT_HOLDS if result and stays_held else EXIT_DOES_NOT_HOLD


def capacity_exit_status(result: WrenchCapacity) -> int:
    """1 the object is not held even with no extra load; else 3 when an LP could not
    decide (the status, an axis or a margin), 0 when every number is an answer."""
    if result.status is WrenchStatus.NOT_HELD:
        return EXIT_DOES_NOT_HOLD
    undecided = (
        result.status is WrenchStatus.SOLVER_FAILED
        or CapacityStatus.SOLVER_FAILED in result.axes.status
        or result.force_margin.status is None
        or result.torque_margin.status is None
    )
    return EXIT_UNDECIDED if undecided else EXIT_HOLDS


def report_stream(args: argparse.Namespace) -> TextIO:
    """Where a command prints its report: stdout, or stderr when ``--json -`` takes it."""
    return sys.stderr if str(getattr(args, "json", None)) == STDOUT else sys.stdout


def json_text(document: Any) -> str:
    """``document`` as indented JSON, a number that is not finite (an undefined bound or
    direction) written as null: strict JSON, as every reader takes it."""

    def finite(value: Any) -> Any:
        if isinstance(value, float) and not math.isfinite(value):
            return None
        if isinstance(value, dict):
            return {key: finite(item) for key, item in value.items()}
        if isinstance(value, (list, tuple)):
            return [finite(item) for item in value]
        return value

    return json.dumps(finite(document), indent=2, allow_nan=False) + "\n"


def write_json(args: argparse.Namespace, document: Any) -> None:
    """Write ``document`` (:func:`json_text`) to ``--json`` (atomically), or to stdout for
    ``--json -``."""
    if str(args.json) == STDOUT:
        sys.stdout.write(json_text(document))
        return
    write_atomic("--json", args.json, json_text(document))
    print(f"Wrote {args.json}", file=report_stream(args))


@contextlib.contextmanager
def dask_client(args: argparse.Namespace) -> Iterator[Any]:
    """The Dask client of ``--scheduler`` or ``--workers`` (None for neither), closed after;
    a scheduler must answer, and have a worker, within ``--timeout`` seconds."""
    client = None
    check_cluster_options(args)
    if args.scheduler is not None:
        client = distributed.connect(args.scheduler, args.timeout)
        slow = distributed.trimming_workers(client)
        if slow:
            print(
                f"statics: {len(slow)} of {len(client.nthreads())} workers run with "
                "MALLOC_TRIM_THRESHOLD_ set (Dask's nanny default), which makes this work "
                "1.3-1.6x slower there; the README's section on Dask shows how to unset it",
                file=sys.stderr,
            )
    elif args.workers is not None:
        client = distributed.local_client(args.workers, args.timeout)
    try:
        yield client
    finally:
        if client is not None:
            cluster = client.cluster
            client.close()
            if cluster is not None:
                cluster.close()


def serve(draw: Callable[[Any], object]) -> None:
    """Draw into a new meshcat server, print its URL and keep it until Ctrl-C."""
    import meshcat

    viewer = meshcat.Visualizer()  # starts a meshcat server on a free local port
    try:
        draw(viewer)
        print(f"Live viewer at {viewer.url()} (Ctrl-C stops it)", flush=True)
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        print("Stopped the viewer.")
    finally:  # meshcat 0.3.2's close() is broken: stop the server process itself
        viewer.window.server_proc.terminate()
        viewer.window.server_proc.wait()
