"""What the commands share: exit codes, output checks, Dask clients and live viewers."""

from __future__ import annotations

import argparse
import contextlib
import sys
import time
from collections.abc import Callable, Iterator
from typing import Any

from statics import distributed
from statics.exceptions import InvalidValueError
from statics.limits import MAX_LOAD
from statics.manipulator.budget import BudgetStatus, TorqueBudget
from statics.validation import output_path

#: Exit status: holds, does not hold, bad input, could not decide.
EXIT_HOLDS, EXIT_DOES_NOT_HOLD, EXIT_BAD_INPUT, EXIT_UNDECIDED = 0, 1, 2, 3
#: The output flags checked before any work.
OUTPUTS = ("json", "html", "out", "plot")


def check_outputs(args: argparse.Namespace) -> None:
    """Refuse unwritable output paths and out-of-range loads before any work starts."""
    for option in OUTPUTS:
        path = getattr(args, option, None)
        if path is not None:
            output_path(f"--{option}", path)
    mass = getattr(args, "mass", None)
    if mass is not None and not 0.0 <= mass <= MAX_LOAD:
        raise InvalidValueError("--mass", mass, f"a finite mass in [0, {MAX_LOAD:g}] kg")


def exit_status(result: TorqueBudget, stays_held: bool = True) -> int:
    """0 holds (and stays held in simulation), 1 does not, 3 a solver could not decide."""
    if result.status is BudgetStatus.SOLVER_FAILED:
        return EXIT_UNDECIDED
    return EXIT_HOLDS if result and stays_held else EXIT_DOES_NOT_HOLD


@contextlib.contextmanager
def dask_client(args: argparse.Namespace) -> Iterator[Any]:
    """The Dask client of ``--scheduler`` or ``--workers`` (None for neither), closed after."""
    client = None
    if args.scheduler is not None:
        client = distributed.connect(args.scheduler)
        slow = distributed.trimming_workers(client)
        if slow:
            print(
                f"statics: {len(slow)} of {len(client.nthreads())} workers run with "
                "MALLOC_TRIM_THRESHOLD_ set (Dask's nanny default), which makes this work "
                "1.3-1.6x slower there; the README's section on Dask shows how to unset it",
                file=sys.stderr,
            )
    elif args.workers is not None:
        client = distributed.local_client(args.workers)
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
