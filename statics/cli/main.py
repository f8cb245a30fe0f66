"""Command line: ``statics budget`` (torque budget of a robot holding an object),
``statics show`` (picture of a two-soft-finger box grasp), ``statics evaluate`` (many grasps),
``statics robot describe`` (joints, limits and fingertips of a robot or spec file).
``statics sweep`` (budgets along a trajectory or over the workspace, serial or on Dask).

Exit status: 0 when the robot holds the object within every limit, 1 when it
does not (over a limit, or slipping), 2 for bad arguments, 3 when a solver
failed and the budget could not be decided. The reports (text and JSON) are in
:mod:`statics.cli.report` and :meth:`statics.TorqueBudget.to_dict`.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
import time
import zipfile
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from statics import distributed
from statics.analysis.forces import contact_forces, gravity_wrench
from statics.analysis.quality import check_batch_size, evaluate_grasps, random_sphere_grasps
from statics.analysis.quality.batch import evaluate_grasps_chunked
from statics.cli.report import (
    closing_dict,
    format_budget,
    format_closing,
    format_hold,
    format_robot,
)
from statics.exceptions import InvalidValueError, StaticsError
from statics.limits import MAX_LOAD
from statics.manipulator.budget import (
    DEFAULT_SAFETY_FACTOR,
    BudgetObjective,
    BudgetStatus,
    TorqueBudget,
    torque_budget,
)
from statics.manipulator.geometry import DetectionStatus, RigidObject
from statics.manipulator.sweep import SWEEP_CHUNK_SIZE
from statics.model.contacts import ContactModel
from statics.model.grasp import box_grasp
from statics.pictures.scenes import Camera, budget_scene, grasp_scene
from statics.sim.hold import simulate_hold
from statics.validation import as_int, input_file, output_path, write_atomic

DEFAULT_ROBOT = "ur5_allegro"
#: Exit status of ``statics budget``: holds, does not hold, bad input, could not decide.
EXIT_HOLDS, EXIT_DOES_NOT_HOLD, EXIT_BAD_INPUT, EXIT_UNDECIDED = 0, 1, 2, 3


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="statics", description="Manipulator statics and grasp analysis."
    )
    commands = parser.add_subparsers(dest="command", required=True)
    budget = commands.add_parser(
        "budget",
        help="joint-torque budget of a robot holding an object",
        description="Can the robot hold the object at its default grasp without slipping "
        "or saturating a motor? Prints joint torques, contact forces, status and capacity.",
    )
    budget.add_argument(
        "--robot",
        default=DEFAULT_ROBOT,
        help=f"a robot name or the path of a spec file (PATH.toml); default {DEFAULT_ROBOT}",
    )
    budget.add_argument("--mass", type=float, default=0.3, help="object mass [kg], default 0.3")
    budget.add_argument("--mu", type=float, default=0.5, help="friction coefficient, default 0.5")
    budget.add_argument(
        "--gamma", type=float, default=0.005, help="torsional friction [m], default 0.005"
    )
    budget.add_argument(
        "--model", default="soft", choices=[m.value for m in ContactModel], help="contact model"
    )
    budget.add_argument("--cone", default="inner", choices=["inner", "outer"])
    budget.add_argument("--edges", type=int, default=8, help="polyhedral cone edges, default 8")
    budget.add_argument(
        "--task-wrench",
        type=float,
        nargs=6,
        metavar=("FX", "FY", "FZ", "TX", "TY", "TZ"),
        help="extra load on the object [N, N m], world axes, about its centre",
    )
    budget.add_argument(
        "--objective",
        default="min_norm",
        choices=[o.value for o in BudgetObjective],
        help="which contact forces: min_norm (default), torque_aware (smallest largest "
        "joint utilisation) or max_margin (farthest inside the cones within every limit)",
    )
    budget.add_argument(
        "--torque-aware", action="store_true", help="same as --objective torque_aware"
    )
    budget.add_argument(
        "--safety-factor",
        type=float,
        default=DEFAULT_SAFETY_FACTOR,
        metavar="S",
        help=f"forces in the cones of mu/S and gamma/S (S >= 1), default {DEFAULT_SAFETY_FACTOR:g}",
    )
    budget.add_argument(
        "--min-normal-force",
        type=float,
        default=0.0,
        metavar="N",
        help="every contact pushes at least this hard [N], default 0",
    )
    budget.add_argument(
        "--object",
        metavar="SHAPE",
        help="object shape: sphere:R, box:X,Y,Z, cylinder:R,H, capsule:R,H [m] or mesh:PATH "
        "(its convex hull), centred where the default grasp holds its object; the hand is "
        "closed on it from its open configuration and the budget uses the detected contacts",
    )
    budget.add_argument(
        "--simulate",
        action="store_true",
        help="also check in MuJoCo that the hand holds the object for 2 s (needs "
        "pip install grasp-statics[sim]); exit status 1 if it slips or drops",
    )
    budget.add_argument("--json", type=Path, metavar="PATH", help="also write the result as JSON")
    budget.add_argument(
        "--html", type=Path, metavar="PATH", help="also write a 3-D picture (static HTML)"
    )
    _picture_options(budget)
    budget.add_argument(
        "--serve",
        action="store_true",
        help="show the picture in a live meshcat viewer (prints its URL; Ctrl-C stops it)",
    )
    show = commands.add_parser(
        "show",
        help="3-D picture of a two-soft-finger box grasp",
        description="Writes a static HTML picture of a box grasp: two "
        "soft fingers on opposite faces of a cube, their friction cones and the min-norm "
        "contact forces holding the cube against gravity.",
    )
    show.add_argument("--html", type=Path, default=Path("grasp.html"), metavar="PATH")
    show.add_argument(
        "--serve",
        action="store_true",
        help="show the picture in a live meshcat viewer (prints its URL; Ctrl-C stops it)",
    )
    show.add_argument("--side", type=float, default=0.1, help="cube side [m], default 0.1")
    show.add_argument("--mass", type=float, default=0.5, help="cube mass [kg], default 0.5")
    show.add_argument("--mu", type=float, default=0.5, help="friction coefficient, default 0.5")
    show.add_argument(
        "--gamma", type=float, default=0.005, help="torsional friction [m], default 0.005"
    )
    evaluate = commands.add_parser(
        "evaluate",
        help="force closure and grasp quality of many grasps",
        description="Force closure, Ferrari-Canny epsilon L1, sigma_min and isotropy of N "
        "grasps, from an .npz file with arrays 'points' and 'normals' (N, k, 3) [m] (inward "
        "normals, object frame), or of random grasps on a 5 cm sphere.",
    )
    source = evaluate.add_mutually_exclusive_group()
    source.add_argument("--grasps", type=Path, metavar="NPZ", help="points and normals (N, k, 3)")
    source.add_argument(
        "--random", type=int, default=1000, metavar="N", help="N random grasps (default 1000)"
    )
    evaluate.add_argument("--contacts", type=int, default=4, help="contacts per random grasp")
    evaluate.add_argument("--seed", type=int, default=0, help="seed of the random grasps")
    evaluate.add_argument("--model", default="soft", choices=[m.value for m in ContactModel])
    evaluate.add_argument("--mu", type=float, default=0.5, help="friction coefficient")
    evaluate.add_argument("--gamma", type=float, default=0.002, help="torsional friction [m]")
    evaluate.add_argument("--edges", type=int, default=8, help="polyhedral cone edges")
    evaluate.add_argument("--json", type=Path, metavar="PATH", help="write per-grasp results")
    evaluate.add_argument(
        "--chunk-size",
        type=int,
        default=distributed.DEFAULT_CHUNK_SIZE,
        help=f"grasps per chunk on a cluster, default {distributed.DEFAULT_CHUNK_SIZE}",
    )
    _cluster_options(evaluate)
    evaluate.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    robot = commands.add_parser("robot", help="inspect a robot or a robot spec file")
    robot_commands = robot.add_subparsers(dest="robot_command", required=True)
    describe = robot_commands.add_parser(
        "describe",
        help="joints, effort limits and their sources, fingertips and frames",
        description="Prints a robot's joints (type, position range, effort limit and its "
        "source), its fingertips (kind, frame, joints) and its frames: what a spec file refers to.",
    )
    describe.add_argument("robot", help="a robot name or the path of a spec file (PATH.toml)")
    _sweep_parser(commands)
    return parser


def _sweep_parser(commands: argparse._SubParsersAction) -> None:
    sweep = commands.add_parser(
        "sweep",
        help="torque budget along a trajectory, or a capacity map over the workspace",
        description="Torque budgets at many configurations with the object fixed in the hand: "
        "from a file of configurations (--q-file, CSV with a header of joint names and an "
        "optional time column, or NPY), or sampled within the arm's joint limits "
        "(--samples), self-collisions left out. Writes a CSV and a PNG plot.",
    )
    source = sweep.add_mutually_exclusive_group(required=True)
    source.add_argument("--q-file", type=Path, metavar="PATH", help="configurations (CSV or NPY)")
    source.add_argument("--samples", type=int, metavar="N", help="N sampled arm configurations")
    sweep.add_argument("--robot", default=DEFAULT_ROBOT, help=f"default {DEFAULT_ROBOT}")
    sweep.add_argument("--joints", nargs="+", metavar="NAME", help="joints to sample (default arm)")
    sweep.add_argument("--seed", type=int, default=0, help="seed of the samples, default 0")
    sweep.add_argument("--mass", type=float, default=0.3, help="object mass [kg], default 0.3")
    sweep.add_argument("--mu", type=float, default=0.5, help="friction coefficient, default 0.5")
    sweep.add_argument("--gamma", type=float, default=0.005, help="torsional friction [m]")
    sweep.add_argument("--model", default="soft", choices=[m.value for m in ContactModel])
    sweep.add_argument("--edges", type=int, default=8, help="polyhedral cone edges, default 8")
    sweep.add_argument("--torque-aware", action="store_true", help="torque-aware contact forces")
    sweep.add_argument(
        "--replace-each", action="store_true", help="place the object afresh at every q"
    )
    sweep.add_argument(
        "--chunk-size",
        type=int,
        default=SWEEP_CHUNK_SIZE,
        help=f"configurations per chunk, default {SWEEP_CHUNK_SIZE}",
    )
    sweep.add_argument("--out", type=Path, metavar="CSV", help="write the results as CSV")
    sweep.add_argument("--plot", type=Path, metavar="PNG", help="write a plot (PNG)")
    _cluster_options(sweep)
    sweep.add_argument("--no-progress", action="store_true", help="hide the progress bar")


def _cluster_options(parser: argparse.ArgumentParser) -> None:
    cluster = parser.add_mutually_exclusive_group()
    cluster.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler (tcp://host:8786)")
    cluster.add_argument("--workers", type=int, metavar="N", help="a local Dask cluster of N")


@contextlib.contextmanager
def _dask_client(args: argparse.Namespace) -> Iterator[Any]:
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


def _picture_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--camera",
        default=Camera.HAND.value,
        choices=[c.value for c in Camera],
        help="what the picture frames: the hand and object (default), the object, the robot",
    )
    parser.add_argument(
        "--full-meshes",
        action="store_true",
        help="picture meshes in float32 (default: packed int16, half the file, same look)",
    )


def _serve(draw) -> None:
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


def _budget(args: argparse.Namespace) -> int:
    import robots  # the command line is the one place statics reaches for robot models
    from robots.closing import close_hand

    assembly = robots.load(args.robot)
    q, held, closing, obj = assembly.q_grasp, None, None, None
    if args.object is not None:
        centre = assembly.place_object(assembly.q_grasp).wMo
        obj = RigidObject.parse(args.object, mass=args.mass).moved_to(centre)
        closing = close_hand(assembly, obj)
        print(format_closing(closing))
        if closing.detection.status is DetectionStatus.PENETRATION:
            print("The object intersects the hand deeper than the tolerance: no budget.")
            return EXIT_DOES_NOT_HOLD
        if not closing.detection.contacts:
            print("No fingertip touches the object: the hand cannot hold it.")
            return EXIT_DOES_NOT_HOLD
        q, held = closing.q, closing.held
    result = torque_budget(
        assembly,
        q,
        held,
        object_mass=args.mass,
        task_wrench=args.task_wrench,
        model=args.model,
        mu=args.mu,
        gamma=args.gamma if ContactModel.parse(args.model).has_torsion else 0.0,
        cone=args.cone,
        edges=args.edges,
        objective=args.objective,
        torque_aware=args.torque_aware,
        safety_factor=args.safety_factor,
        min_normal_force=args.min_normal_force,
    )
    print(format_budget(result, fingers={t.name: t.joints for t in assembly.fingertips}))
    stays_held = True
    if args.simulate:
        gamma = args.gamma if ContactModel.parse(args.model).has_torsion else 0.0
        hold = simulate_hold(assembly, result, obj=obj, mu=args.mu, gamma=gamma)
        print(format_hold(hold))
        stays_held = bool(hold)
    if args.json is not None:
        data = result.to_dict()
        if closing is not None:
            data["closing"] = closing_dict(closing)
        write_atomic("--json", args.json, json.dumps(data, indent=2) + "\n")
        print(f"Wrote {args.json}")
    link_contacts = () if closing is None else closing.detection.link_contacts
    picture = {"camera": args.camera, "full_meshes": args.full_meshes}
    picture["link_contacts"] = link_contacts
    if args.html is not None:
        scene = budget_scene(assembly, result, obj, **picture)
        print(f"Wrote {scene.save_html(args.html)}")
    if args.serve:
        _serve(lambda viewer: budget_scene(assembly, result, obj, viewer=viewer, **picture))
    return _exit_status(result, stays_held)


def _exit_status(result: TorqueBudget, stays_held: bool = True) -> int:
    """0 holds (and stays held in simulation), 1 does not, 3 a solver could not decide."""
    if result.status is BudgetStatus.SOLVER_FAILED:
        return EXIT_UNDECIDED
    return EXIT_HOLDS if result and stays_held else EXIT_DOES_NOT_HOLD


def _show(args: argparse.Namespace) -> int:
    grasp = box_grasp(0.5 * args.side, args.mu, args.gamma)
    w_ext = gravity_wrench(args.mass, np.eye(3))
    forces = contact_forces(grasp, w_ext)
    print(f"Seed box grasp, {args.side:g} m cube of {args.mass:g} kg: {forces.status.name}")
    for c, f in zip(grasp.contacts, forces.contact_forces):
        print(f"  {c.name}: f = {np.array2string(f, precision=3)} (contact frame, N and N m)")
    scene = grasp_scene(forces, "box", np.full(3, args.side))
    print(f"Wrote {scene.save_html(args.html)}")
    if args.serve:
        _serve(lambda viewer: grasp_scene(forces, "box", np.full(3, args.side), viewer=viewer))
    return 0 if forces else 1


def _load_grasps(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Arrays 'points' and 'normals' of an .npz file (no pickles), or a one-line error."""
    path = input_file("--grasps", path)
    allowed = "an .npz file (numpy.savez) with arrays 'points' and 'normals' (N, k, 3)"
    try:
        data = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as error:
        reason = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise InvalidValueError("--grasps", str(path), f"{allowed} ({reason})") from None
    if not isinstance(data, np.lib.npyio.NpzFile):
        raise InvalidValueError("--grasps", str(path), f"{allowed}, not a single .npy array")
    try:
        with data:
            return data["points"], data["normals"]
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as error:
        reason = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise InvalidValueError("--grasps", str(path), f"{allowed} ({reason})") from None


def _evaluate(args: argparse.Namespace) -> int:
    if args.grasps is not None:
        points, normals = _load_grasps(args.grasps)
        source = str(args.grasps)
    else:
        as_int("--random", args.random, 1)
        as_int("--contacts", args.contacts, 1)
        as_int("--seed", args.seed, 0, 2**63 - 1)
        check_batch_size(args.random, args.contacts, args.edges)
        points, normals = random_sphere_grasps(args.random, args.contacts, args.seed)
        source = f"{args.random} random grasps of {args.contacts} contacts (seed {args.seed})"
    gamma = args.gamma if ContactModel.parse(args.model).has_torsion else 0.0
    as_int("--chunk-size", args.chunk_size, 1)
    start = time.perf_counter()
    with _dask_client(args) as client:
        options = {"progress": not args.no_progress}
        if client is None:
            q = evaluate_grasps(points, normals, args.mu, args.model, gamma, args.edges, **options)
        else:
            q = evaluate_grasps_chunked(
                points,
                normals,
                args.mu,
                args.model,
                gamma,
                args.edges,
                chunk_size=args.chunk_size,
                client=client,
                **options,
            )
    elapsed = time.perf_counter() - start
    n = len(q.epsilon)
    closed = q.epsilon[q.force_closure]
    print(f"{source}: {args.model} contacts, mu = {args.mu:g}, inner {args.edges}-edge cones")
    print(f"force closure: {int(q.force_closure.sum())} of {n}")
    if closed.size:
        best = int(np.argmax(q.epsilon))
        print(
            f"epsilon L1 (closure grasps): median {np.median(closed):.4g}, "
            f"max {q.epsilon[best]:.4g} (grasp {best}); torques divided by L = contact radius"
        )
    print(f"{elapsed:.2f} s, {n / elapsed:.0f} grasps/s")
    if args.json is not None:
        data = {
            "force_closure": q.force_closure.tolist(),
            "epsilon_l1": q.epsilon.tolist(),
            "epsilon_status": [s.name for s in q.epsilon_status],
            "sigma_min": q.sigma_min.tolist(),
            "isotropy": q.isotropy.tolist(),
            "length_m": q.length.tolist(),
        }
        write_atomic("--json", args.json, json.dumps(data) + "\n")
        print(f"Wrote {args.json}")
    return 0


def _robot(args: argparse.Namespace) -> int:
    import robots

    print(format_robot(robots.load(args.robot)))
    return 0


def _sweep(args: argparse.Namespace) -> int:
    """``statics sweep``: arrays of budgets, a summary, a CSV and a plot."""
    import functools

    import robots
    from statics.manipulator.budget import BudgetStatus as Status
    from statics.manipulator.sweep import BUDGET_STATUSES, hand_joint, sweep
    from statics.manipulator.trajectory import read_trajectory, write_result_csv
    from statics.manipulator.workspace import arm_joints, sample_configurations
    from statics.pictures.plots import trajectory_plot, workspace_plot

    assembly = robots.load(args.robot)
    model = assembly.model
    time_s = None
    if args.q_file is not None:
        trajectory = read_trajectory(args.q_file, model, assembly.q_grasp)
        Q, time_s, joints = trajectory.Q, trajectory.time, trajectory.joints
        print(f"{args.q_file}: {len(Q)} configurations, {len(joints)} joints set")
    else:
        tips = [tip.frame_id for tip in assembly.fingertips]
        joints = tuple(args.joints or arm_joints(model, hand_joint(model, tips)))
        samples = sample_configurations(
            model, assembly.collision_model, assembly.q_grasp, joints, args.samples, args.seed
        )
        Q = samples.Q
        print(
            f"{len(Q)} configurations of {', '.join(joints)} (seed {args.seed}), "
            f"{samples.in_collision} of {samples.drawn} draws in self-collision left out"
        )
    gamma = args.gamma if ContactModel.parse(args.model).has_torsion else 0.0
    start = time.perf_counter()
    with _dask_client(args) as client:
        result = sweep(
            assembly,
            Q,
            replace_each=args.replace_each,
            chunk_size=args.chunk_size,
            progress=not args.no_progress,
            client=client,
            recipe=functools.partial(robots.load, args.robot),
            object_mass=args.mass,
            model=args.model,
            mu=args.mu,
            gamma=gamma,
            edges=args.edges,
            torque_aware=args.torque_aware,
        )
    elapsed = time.perf_counter() - start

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
    if args.out is not None:
        print(f"Wrote {write_result_csv(args.out, result, time_s, Q, joints, model)}")
    if args.plot is not None:
        if args.q_file is not None:
            print(f"Wrote {trajectory_plot(result, args.plot, time_s)}")
        else:
            print(f"Wrote {workspace_plot(result, args.plot)}")
    if np.any(result.status == BUDGET_STATUSES.index(Status.SOLVER_FAILED)):
        return EXIT_UNDECIDED
    return EXIT_HOLDS if result.ok.all() else EXIT_DOES_NOT_HOLD


_COMMANDS = {
    "budget": _budget,
    "show": _show,
    "evaluate": _evaluate,
    "robot": _robot,
    "sweep": _sweep,
}


def _check_outputs(args: argparse.Namespace) -> None:
    """Refuse unwritable output paths and out-of-range loads before any work starts."""
    for option in ("json", "html"):
        path = getattr(args, option, None)
        if path is not None:
            output_path(f"--{option}", path)
    mass = getattr(args, "mass", None)
    if mass is not None and not 0.0 <= mass <= MAX_LOAD:
        raise InvalidValueError("--mass", mass, f"a finite mass in [0, {MAX_LOAD:g}] kg")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``statics`` console script.

    Exit status: 0 holds, 1 does not hold, 2 bad input (one line on stderr, never a
    traceback), 3 a solver could not decide. Output closed early (``| head``) ends
    quietly with status 0.
    """
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        _check_outputs(args)
        status = _COMMANDS[args.command](args)
        sys.stdout.flush()  # a closed pipe shows here, not at the interpreter's exit
        return status
    except StaticsError as error:
        message = " ".join(str(error).split())
        print(f"statics {args.command}: error: {message}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenPipeError:
        # The reader went away (``statics ... | head``): as Python's documentation of
        # SIGPIPE recommends, point stdout at devnull so that the exit flush is quiet.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return EXIT_HOLDS


if __name__ == "__main__":
    sys.exit(main())
