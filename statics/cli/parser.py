"""The command line's arguments: one parser, with the argument groups the commands share.

Every budget option (:class:`statics.BudgetOptions`) is declared once, in
:func:`add_budget_options`, and read back once, by :func:`budget_options`: the
``budget``, ``capacity`` and ``sweep`` commands take the same flags with the same
names and defaults. Without ``--model``, a robot whose object is bolted to it (its
placement is one fingertip of kind ``rigid``) gets the ``rigid`` model, any other the
options' default.
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from robots.assembly import Assembly, joint_velocity_index
from robots.fingertips import ContactKind
from statics import distributed
from statics.exceptions import InvalidValueError
from statics.manipulator.budget import BudgetObjective, BudgetOptions, PassiveForces
from statics.manipulator.sweep import SWEEP_CHUNK_SIZE
from statics.model.cones import ConeApproximation
from statics.model.contacts import ContactModel
from statics.pictures.scenes import Camera

DEFAULT_ROBOT = "ur5_allegro"
#: The title of the budget options' argument group (how a test finds them).
BUDGET_OPTIONS = "budget options"
#: The flag of each :class:`BudgetOptions` field.
OPTION_FLAGS = {
    "object_mass": "--mass",
    "task_wrench": "--task-wrench",
    "model": "--model",
    "mu": "--mu",
    "gamma": "--gamma",
    "cone": "--cone",
    "edges": "--edges",
    "objective": "--objective",
    "safety_factor": "--safety-factor",
    "min_normal_force": "--min-normal-force",
    "effort_limits": "--effort-limit",
    "capacity_direction": "--capacity-direction",
    "allow_outside_limits": "--allow-outside-limits",
    "passive_internal_forces": "--passive-internal-forces",
}


def for_command_line(error: Exception) -> str:
    """The one-line message of ``error``, with the flag in place of the option it names."""
    message = " ".join(str(error).split())
    name = getattr(error, "name", None)
    if isinstance(name, str) and name in OPTION_FLAGS and message.startswith(f"{name}="):
        message = OPTION_FLAGS[name] + message[len(name) :]
    return message.replace("pass allow_outside_limits=True", "pass --allow-outside-limits")


_DEFAULTS = BudgetOptions()


def add_budget_options(parser: argparse.ArgumentParser) -> None:
    """Every :class:`BudgetOptions` field as a flag, with its default."""
    group = parser.add_argument_group(BUDGET_OPTIONS)
    d = _DEFAULTS
    group.add_argument(
        "--mass",
        type=float,
        default=d.object_mass,
        help=f"object mass [kg], default {d.object_mass}",
    )
    group.add_argument(
        "--task-wrench",
        type=float,
        nargs=6,
        metavar=("FX", "FY", "FZ", "TX", "TY", "TZ"),
        help="extra load on the object [N, N m], world axes, about its centre",
    )
    group.add_argument(
        "--model",
        choices=[m.value for m in ContactModel],
        help=f"contact model, default {d.model.value} ({ContactModel.RIGID.value} for an "
        "object bolted to the robot: a placement fingertip of kind = 'rigid')",
    )
    group.add_argument(
        "--mu", type=float, default=d.mu, help=f"friction coefficient, default {d.mu}"
    )
    group.add_argument(
        "--gamma",
        type=float,
        default=d.gamma,
        help=f"torsional friction [m] of the soft models, default {d.gamma}",
    )
    group.add_argument("--cone", default=d.cone.value, choices=[c.value for c in ConeApproximation])
    group.add_argument(
        "--edges", type=int, default=d.edges, help=f"polyhedral cone edges, default {d.edges}"
    )
    _force_options(group)


def _force_options(group: argparse._ArgumentGroup) -> None:
    """The options of the contact forces and of the joints."""
    d = _DEFAULTS
    group.add_argument(
        "--objective",
        default=d.objective.value,
        choices=[o.value for o in BudgetObjective],
        help="which contact forces: min_norm (default), torque_aware (smallest largest "
        "joint utilisation) or max_margin (farthest inside the cones within every limit)",
    )
    group.add_argument(
        "--torque-aware",
        action="store_true",
        help="deprecated: same as --objective torque_aware",
    )
    group.add_argument(
        "--safety-factor",
        type=float,
        default=d.safety_factor,
        metavar="S",
        help=f"forces in the cones of mu/S and gamma/S (S >= 1), default {d.safety_factor:g}",
    )
    group.add_argument(
        "--min-normal-force",
        type=float,
        default=d.min_normal_force,
        metavar="N",
        help="every contact pushes at least this hard [N], default 0",
    )
    group.add_argument(
        "--effort-limit",
        nargs="+",
        metavar="JOINT=VALUE",
        help="replace joints' effort limits [N m or N], e.g. --effort-limit elbow_joint=50",
    )
    group.add_argument(
        "--capacity-direction",
        type=float,
        nargs=6,
        metavar=("FX", "FY", "FZ", "TX", "TY", "TZ"),
        help="report the largest scale of this task-wrench direction (world axes) as the "
        "capacity, instead of the largest mass",
    )
    group.add_argument(
        "--allow-outside-limits",
        action="store_true",
        help="accept configurations outside the joint position limits",
    )
    group.add_argument(
        "--passive-internal-forces",
        default=d.passive_internal_forces.value,
        choices=[p.value for p in PassiveForces],
        help="exclude (default): no force that no joint produces (the squeeze of a rigid "
        "fork); allow: the gripper has a real preload that supplies it",
    )


def budget_options(args: argparse.Namespace, robot: Assembly) -> BudgetOptions:
    """The :class:`BudgetOptions` of the flags of :func:`add_budget_options`.

    Raises:
        InvalidValueError: a bad flag, or a friction ``--model`` for a robot whose object
            is bolted to it (:func:`bolted`), which needs the rigid model (its default).
    """
    objective = args.objective
    if args.torque_aware:
        if objective not in ("min_norm", "torque_aware"):
            raise InvalidValueError("--torque-aware", True, f"not with --objective {objective}")
        objective = "torque_aware"
    return BudgetOptions(
        object_mass=args.mass,
        task_wrench=np.zeros(6) if args.task_wrench is None else args.task_wrench,
        model=contact_model(args, robot),
        mu=args.mu,
        gamma=args.gamma,
        cone=args.cone,
        edges=args.edges,
        objective=objective,
        safety_factor=args.safety_factor,
        min_normal_force=args.min_normal_force,
        effort_limits=effort_limits(args.effort_limit, robot),
        capacity_direction=args.capacity_direction,
        allow_outside_limits=args.allow_outside_limits,
        passive_internal_forces=args.passive_internal_forces,
    )


def bolted(robot: Assembly) -> bool:
    """Whether the robot's object is bolted to it: the fingertips that place it
    (:attr:`robots.Assembly.placement_fingertips`, default all) are rigid attachments."""
    names = robot.placement_fingertips
    tips = [t for t in robot.fingertips if names is None or t.name in names]
    return bool(tips) and all(t.kind is ContactKind.RIGID for t in tips)


def contact_model(args: argparse.Namespace, robot: Assembly) -> ContactModel:
    """The contact model of ``--model``; without it ``rigid`` for a robot whose object is
    bolted to it (:func:`bolted`, and no ``--object`` given), else the default model.

    Raises:
        InvalidValueError: a friction model for a bolted object.
    """
    attached = bolted(robot) and getattr(args, "object", None) is None
    if args.model is None:
        return ContactModel.RIGID if attached else _DEFAULTS.model
    model = ContactModel.parse(args.model)
    if attached and model is not ContactModel.RIGID:
        raise InvalidValueError(
            "--model",
            args.model,
            f"{ContactModel.RIGID.value!r} (the default here) for {robot.name}, whose object is "
            "bolted to it (a fingertip of kind = 'rigid'): no friction holds it",
        )
    return model


def effort_limits(pairs: list[str] | None, robot: Assembly) -> np.ndarray | None:
    """The robot's effort limits with the ``JOINT=VALUE`` pairs of ``--effort-limit``."""
    if not pairs:
        return None
    limits = np.array(robot.effort_limits, dtype=float)
    for pair in pairs:
        joint, sep, value = pair.partition("=")
        if not sep:
            raise InvalidValueError("--effort-limit", pair, "JOINT=VALUE pairs")
        try:
            limit = float(value)
        except ValueError:
            raise InvalidValueError("--effort-limit", pair, "a number after '='") from None
        limits[joint_velocity_index(robot.model, joint)] = limit
    return limits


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
    parser.add_argument(
        "--serve",
        action="store_true",
        help="show the picture in a live meshcat viewer (prints its URL; Ctrl-C stops it)",
    )


def _cluster_options(parser: argparse.ArgumentParser) -> None:
    cluster = parser.add_mutually_exclusive_group()
    cluster.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler (tcp://host:8786)")
    cluster.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="a local Dask cluster of N processes "
        f"(at most {distributed.MAX_WORKERS_PER_CORE} per core)",
    )
    parser.add_argument(
        "--timeout",
        type=float,
        default=distributed.DEFAULT_SCHEDULER_TIMEOUT,
        metavar="SECONDS",
        help="how long to wait for the scheduler to connect, answer and have a worker, "
        f"default {distributed.DEFAULT_SCHEDULER_TIMEOUT:g} s",
    )
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")


def _robot_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--robot",
        default=DEFAULT_ROBOT,
        help=f"a robot name or the path of a spec file (PATH.toml); default {DEFAULT_ROBOT}",
    )


def _budget_parser(commands: Any) -> argparse.ArgumentParser:
    budget = commands.add_parser(
        "budget",
        help="joint-torque budget of a robot holding an object",
        description="Can the robot hold the object at its default grasp without slipping "
        "or saturating a motor? Prints joint torques, contact forces, status and capacity.",
    )
    _robot_option(budget)
    add_budget_options(budget)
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
    budget.add_argument(
        "--json", type=Path, metavar="PATH", help="also write the result as JSON (- for stdout)"
    )
    budget.add_argument(
        "--html", type=Path, metavar="PATH", help="also write a 3-D picture (static HTML)"
    )
    _picture_options(budget)
    return budget


def _capacity_parser(commands: Any) -> argparse.ArgumentParser:
    capacity = commands.add_parser(
        "capacity",
        help="wrench capacity: the extra loads the robot resists, along every axis",
        description="The extra forces and torques (world axes, about the object's centre) "
        "that the robot resists on top of the object's weight and the task load, at one "
        "configuration: the largest along each world axis and what binds it, and the force "
        "and torque margins (the largest load resisted in every direction) with the weakest "
        "direction. Exit status 0 when the object is held with no extra load.",
    )
    _robot_option(capacity)
    where = capacity.add_mutually_exclusive_group()
    where.add_argument(
        "--q",
        type=float,
        nargs="+",
        metavar="Q",
        help="the configuration, nq values in the model's order [rad or m]; default q_grasp",
    )
    where.add_argument(
        "--q-file",
        type=Path,
        metavar="PATH",
        help="the configuration from a file of one row: CSV with a header of joint names "
        "(the others keep q_grasp), or an NPY of nq values",
    )
    add_budget_options(capacity)
    capacity.add_argument(
        "--json", type=Path, metavar="PATH", help="also write the result as JSON (- for stdout)"
    )
    capacity.add_argument(
        "--html",
        type=Path,
        metavar="PATH",
        help="also write a 3-D picture (static HTML): the budget's, with the force polytope",
    )
    _picture_options(capacity)
    return capacity


def _show_parser(commands: Any) -> argparse.ArgumentParser:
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
    return show


def _evaluate_parser(commands: Any) -> argparse.ArgumentParser:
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
    return evaluate


def _robot_parser(commands: Any) -> argparse.ArgumentParser:
    robot = commands.add_parser("robot", help="inspect a robot, or write a spec for one")
    robot_commands = robot.add_subparsers(dest="robot_command", required=True)
    describe = robot_commands.add_parser(
        "describe",
        help="joints, effort limits and their sources, links, fingertips and frames",
        description="Prints a robot's joints (type, position range, effort limit and its "
        "source, the URDF's effort), its links with their collision geometry, its "
        "fingertips (kind, frame, joints) or, without any, the frames that could be "
        "fingertips, and its frames: what a spec file refers to. ROBOT is a robot name, "
        "a spec file (PATH.toml), an example-robot-data name or a URDF file (no spec needed).",
    )
    describe.add_argument(
        "robot", help="a robot name, PATH.toml, an example-robot-data name or PATH.urdf"
    )
    init = robot_commands.add_parser(
        "init",
        help="print a starting spec (TOML) for an example-robot-data robot or a URDF",
        description="Prints a commented starting spec: the model (and --hand mounted on "
        "its end frame), every joint, the URDF's effort limits flagged as such, q_grasp "
        "and q_open at the neutral configuration, and the candidate fingertip frames as "
        "commented [[fingertips]] entries. Save it (statics robot init X > my.toml), check "
        "it with statics robot describe my.toml, then choose the fingertips.",
    )
    init.add_argument("robot", help="an example-robot-data name or PATH.urdf (the arm, or a hand)")
    init.add_argument(
        "--hand", metavar="ROBOT", help="a hand (example-robot-data name or PATH.urdf) to mount"
    )
    return robot


def _sweep_parser(commands: Any) -> argparse.ArgumentParser:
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
    source.add_argument(
        "--samples",
        type=int,
        metavar="N",
        help="N sampled arm configurations (as many as the sweep's memory limit allows)",
    )
    _robot_option(sweep)
    sweep.add_argument("--joints", nargs="+", metavar="NAME", help="joints to sample (default arm)")
    sweep.add_argument("--seed", type=int, default=0, help="seed of the samples, default 0")
    add_budget_options(sweep)
    sweep.add_argument(
        "--replace-each", action="store_true", help="place the object afresh at every q"
    )
    sweep.add_argument(
        "--wrench-margin",
        action="store_true",
        help="also the wrench capacity's force and torque margins at every q (CSV columns; "
        "--plot of --samples is then coloured by the force margin)",
    )
    sweep.add_argument(
        "--chunk-size",
        type=int,
        default=SWEEP_CHUNK_SIZE,
        help=f"configurations per chunk, default {SWEEP_CHUNK_SIZE}",
    )
    sweep.add_argument(
        "--out", type=Path, metavar="CSV", help="write the results as CSV (replaced whole)"
    )
    sweep.add_argument(
        "--plot", type=Path, metavar="PNG", help="write a plot (a NAME.png, replaced whole)"
    )
    _cluster_options(sweep)
    return sweep


def build_parsers() -> tuple[argparse.ArgumentParser, Mapping[str, argparse.ArgumentParser]]:
    """The ``statics`` parser, and the parser of each command by name (``budget``,
    ``capacity``, ``show``, ``evaluate``, ``robot``, ``sweep``)."""
    parser = argparse.ArgumentParser(
        prog="statics", description="Manipulator statics and grasp analysis."
    )
    commands = parser.add_subparsers(dest="command", required=True)
    adders = (
        _budget_parser,
        _capacity_parser,
        _show_parser,
        _evaluate_parser,
        _robot_parser,
        _sweep_parser,
    )
    return parser, {name: add(commands) for name, add in zip(COMMANDS, adders)}


#: The commands, in the order of ``statics --help``.
COMMANDS = ("budget", "capacity", "show", "evaluate", "robot", "sweep")
