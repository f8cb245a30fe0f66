"""``statics sweep``: budgets along a trajectory or over the workspace, a CSV and a plot."""

from __future__ import annotations

import argparse
import functools
import time

import numpy as np

import robots
from statics.cli.common import (
    EXIT_DOES_NOT_HOLD,
    EXIT_HOLDS,
    EXIT_UNDECIDED,
    check_cluster_options,
    dask_client,
)
from statics.cli.parser import budget_options
from statics.exceptions import InvalidValueError
from statics.limits import MAX_INPUT_FILE_BYTES
from statics.manipulator.budget import BudgetStatus
from statics.manipulator.sweep import BUDGET_STATUSES, Sweep, sweep
from statics.manipulator.torques import hand_joint
from statics.manipulator.trajectory import read_trajectory, write_result_csv
from statics.manipulator.workspace import arm_joints, sample_configurations, sampleable_joints
from statics.pictures.plots import trajectory_plot, workspace_plot
from statics.validation import as_int, check_sweep_size, input_file


def _configurations(
    args: argparse.Namespace, assembly: robots.Assembly
) -> tuple[np.ndarray, np.ndarray | None, tuple[str, ...]]:
    """The configurations of ``--q-file`` or ``--samples``, their times (or None) and the
    joints they set."""
    model = assembly.model
    if args.q_file is not None:
        trajectory = read_trajectory(args.q_file, model, assembly.q_grasp)
        count, set_ = len(trajectory.Q), len(trajectory.joints)
        print(f"{args.q_file}: {count} configurations, {set_} joints set")
        return trajectory.Q, trajectory.time, trajectory.joints
    tips = [tip.frame_id for tip in assembly.fingertips]
    joints = tuple(args.joints or arm_joints(model, hand_joint(model, tips)))
    if not joints:
        raise InvalidValueError(
            "--joints",
            "(not given, and no arm carries every fingertip: a hand on a fixed base)",
            f"the joints to sample, --joints NAME ..., of: {', '.join(sampleable_joints(model))}",
        )
    samples = sample_configurations(
        model, assembly.collision_model, assembly.q_grasp, joints, args.samples, args.seed
    )
    print(
        f"{len(samples.Q)} configurations of {', '.join(joints)} (seed {args.seed}), "
        f"{samples.in_collision} of {samples.drawn} draws in self-collision left out"
    )
    return samples.Q, None, joints


def _summary(result: Sweep, elapsed: float, time_s: np.ndarray | None) -> None:
    def at(i: int) -> str:
        return f"configuration {i}" if time_s is None else f"t = {time_s[i]:g} s"

    i, j = result.worst
    print(f"{len(result)} configurations in {elapsed:.2f} s ({len(result) / elapsed:.0f}/s)")
    print(f"holds at {int(result.ok.sum())} of {len(result)}")
    print(
        f"worst point: {at(i)}, joint {result.joint_names[j]}, "
        f"utilisation {result.utilisation[i, j]:.3f}"
    )
    capacities = result.capacity if result.capacity is not None else np.zeros(len(result))
    k = int(np.argmin(capacities))
    capacity = result[k].capacity
    binding = "" if capacity is None else f" ({capacity.binding})"
    print(f"smallest capacity: {capacities[k]:.4g} kg at {at(k)}{binding}")
    if result.force_margin is not None and result.torque_margin is not None:
        for values, what, unit in (
            (result.force_margin, "force", "N"),
            (result.torque_margin, "torque", "N m"),
        ):
            k = int(np.nanargmin(values)) if not np.isnan(values).all() else 0
            print(f"smallest {what} margin: {values[k]:.4g} {unit} at {at(k)}")


def run(args: argparse.Namespace) -> int:
    """Check the arguments (before any work: the input file regular and bounded, the
    counts, the seed, the cluster flags, the memory of ``--samples``), sweep the
    configurations, print a summary, write the CSV and the plot (atomically)."""
    if args.q_file is not None:
        input_file("--q-file", args.q_file, MAX_INPUT_FILE_BYTES)
    else:
        as_int("--samples", args.samples, 1)
    as_int("--seed", args.seed, 0, 2**63 - 1)
    as_int("--chunk-size", args.chunk_size, 1)
    check_cluster_options(args)
    assembly = robots.load(args.robot)
    options = budget_options(args, assembly)
    if args.q_file is None:
        model, tips = assembly.model, assembly.placement_fingertips or assembly.fingertips
        sizes = (model.nq, model.nv, len(tips), options.model.dim, args.chunk_size)
        check_sweep_size("--samples", args.samples, *sizes, args.replace_each)
    Q, time_s, joints = _configurations(args, assembly)
    start = time.perf_counter()
    with dask_client(args) as client:
        result = sweep(
            assembly,
            Q,
            options=options,
            replace_each=args.replace_each,
            wrench_margin=args.wrench_margin,
            chunk_size=args.chunk_size,
            progress=not args.no_progress,
            client=client,
            recipe=functools.partial(robots.load, args.robot),
        )
    _summary(result, time.perf_counter() - start, time_s)
    if args.out is not None:
        columns = (result, time_s, Q, joints, assembly.model)
        print(f"Wrote {write_result_csv(args.out, *columns, name='--out')}")
    if args.plot is not None:
        if args.q_file is not None:
            print(f"Wrote {trajectory_plot(result, args.plot, time_s, name='--plot')}")
        else:
            colour = "force_margin" if args.wrench_margin else "capacity"
            plot = workspace_plot(result, args.plot, name="--plot", colour=colour)
            print(f"Wrote {plot}")
    if np.any(result.status == BUDGET_STATUSES.index(BudgetStatus.SOLVER_FAILED)):
        return EXIT_UNDECIDED
    return EXIT_HOLDS if result.ok.all() else EXIT_DOES_NOT_HOLD
