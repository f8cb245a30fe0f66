"""``statics capacity``: the wrench capacity of a robot holding an object at one
configuration, as text, JSON and a picture (the budget's, with the force polytope)."""

from __future__ import annotations

import argparse
import time

import numpy as np

import robots
from statics.cli.common import (
    EXIT_UNDECIDED,
    capacity_exit_status,
    report_stream,
    serve,
    write_json,
)
from statics.cli.parser import budget_options
from statics.cli.report import format_capacity
from statics.exceptions import InvalidValueError, SolverError
from statics.limits import MAX_INPUT_FILE_BYTES
from statics.manipulator.budget import torque_budget
from statics.manipulator.trajectory import read_trajectory
from statics.manipulator.wrench_capacity import WrenchCapacity, wrench_capacity
from statics.pictures.capacity import CapacityScene, capacity_scene
from statics.validation import as_array, input_file


def configuration(args: argparse.Namespace, assembly: robots.Assembly) -> np.ndarray:
    """The configuration of ``--q`` (nq values) or ``--q-file`` (one row), else q_grasp.

    Raises:
        ShapeError, NonFiniteError: ``--q`` is not nq finite numbers.
        PathError, FileFormatError, ResourceLimitError: a bad ``--q-file``;
        InvalidValueError: one with more than one configuration.
    """
    model = assembly.model
    if args.q is not None:
        return as_array("--q", args.q, (model.nq,))
    if args.q_file is None:
        return np.array(assembly.q_grasp)
    trajectory = read_trajectory(
        input_file("--q-file", args.q_file, MAX_INPUT_FILE_BYTES), model, assembly.q_grasp
    )
    if len(trajectory.Q) != 1:
        raise InvalidValueError(
            "--q-file", f"{args.q_file} ({len(trajectory.Q)} rows)", "a file of one configuration"
        )
    return trajectory.Q[0]


def _timing_line(result: WrenchCapacity) -> str:
    steps = ", ".join(
        f"{name} {1e3 * t:.1f}" for name, t in result.timings.items() if name != "total"
    )
    return f"Computed in {1e3 * result.timings['total']:.1f} ms ({steps} ms)"


def run(args: argparse.Namespace) -> int:
    """Load the robot, compute the wrench capacity at the configuration, report it, write
    the JSON and the picture; the exit status of :func:`capacity_exit_status`."""
    out = report_stream(args)
    assembly = robots.load(args.robot)
    options = budget_options(args, assembly)
    q = configuration(args, assembly)
    result = wrench_capacity(assembly, q, None, options)
    print(format_capacity(result), file=out)
    print(_timing_line(result), file=out)
    if args.json is not None:
        write_json(args, result.to_dict())
    if args.html is not None or args.serve:
        start = time.perf_counter()
        try:
            polytope = result.force_polytope()
        except SolverError as error:
            print(f"statics capacity: no picture: {error}", file=out)
            return EXIT_UNDECIDED
        budget = torque_budget(assembly, result.q, result.held, options)
        picture = {"camera": args.camera, "full_meshes": args.full_meshes}
        elapsed = time.perf_counter() - start
        print(
            f"Force polytope: {len(polytope.vertices)} vertices, {polytope.volume:.4g} N^3 "
            f"({1e3 * elapsed:.0f} ms)",
            file=out,
        )
        if args.html is not None:
            scene: CapacityScene = capacity_scene(assembly, budget, result, polytope, **picture)
            print(f"Wrote {scene.save_html(args.html)}", file=out)
        if args.serve:
            serve(
                lambda viewer: capacity_scene(
                    assembly, budget, result, polytope, viewer=viewer, **picture
                )
            )
    return capacity_exit_status(result)
