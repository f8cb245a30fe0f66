"""Command line: ``statics budget`` (torque budget of a robot holding an object),
``statics capacity`` (the extra loads it resists, along every axis), ``statics show``
(picture of a two-soft-finger box grasp), ``statics evaluate`` (many grasps),
``statics robot describe`` (joints, limits and fingertips of a robot or spec file),
``statics sweep`` (budgets along a trajectory or over the workspace, serial or on Dask).

The arguments are in :mod:`statics.cli.parser`, each command in a module of its own
(:mod:`statics.cli.budget`, ...), the text reports in :mod:`statics.cli.report`.

Exit status: 0 when the robot holds the object within every limit, 1 when it
does not (over a limit, or slipping), 2 for bad arguments, 3 when a solver
failed and the budget (or the capacity) could not be decided.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Sequence

from statics.cli import budget, capacity, evaluate, robot, show, sweep
from statics.cli.common import EXIT_BAD_INPUT, EXIT_HOLDS, check_outputs
from statics.cli.parser import build_parsers, for_command_line
from statics.exceptions import StaticsError

_COMMANDS: dict[str, Callable[[argparse.Namespace], int]] = {
    "budget": budget.run,
    "capacity": capacity.run,
    "show": show.run,
    "evaluate": evaluate.run,
    "robot": robot.run,
    "sweep": sweep.run,
}


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``statics`` console script.

    Exit status: 0 holds, 1 does not hold, 2 bad input (one line on stderr, never a
    traceback), 3 a solver could not decide. Output closed early (``| head``) ends
    quietly with status 0.
    """
    parser, _ = build_parsers()
    args = parser.parse_args(argv)
    try:
        check_outputs(args)
        status = _COMMANDS[args.command](args)
        sys.stdout.flush()  # a closed pipe shows here, not at the interpreter's exit
        return status
    except StaticsError as error:
        print(f"statics {args.command}: error: {for_command_line(error)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenPipeError:
        # The reader went away (``statics ... | head``): as Python's documentation of
        # SIGPIPE recommends, point stdout at devnull so that the exit flush is quiet.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return EXIT_HOLDS


if __name__ == "__main__":
    sys.exit(main())
