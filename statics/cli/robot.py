"""``statics robot describe`` (a robot's joints, limits, links, fingertips and frames) and
``statics robot init`` (a starting spec for an example-robot-data robot or a URDF)."""

from __future__ import annotations

import argparse
from pathlib import Path

import robots
from robots.sources import robot_names
from statics.cli.report import format_robot
from statics.exceptions import UnknownNameError


def assembly_of(name: str) -> robots.Assembly:
    """The assembly ``statics robot describe`` shows: a registered robot or a spec file,
    else an example-robot-data robot or a URDF file as :func:`robots.starter_spec`
    describes it (no fingertips, URDF limits flagged).

    Raises:
        UnknownNameError: none of these (close matches of every kind listed).
    """
    if name in robots.available() or name.endswith(".toml"):
        return robots.load(name)
    if name in robot_names() or Path(name).is_file():
        return robots.from_spec(robots.starter_spec(name))
    raise UnknownNameError(
        "robot (a robot name, PATH.toml, an example-robot-data name or PATH.urdf)",
        name,
        [*robots.available(), *robot_names()],
    )


def run(args: argparse.Namespace) -> int:
    """Print the description of ``args.robot``, or a starting spec for it."""
    if args.robot_command == "init":
        print(robots.starter_spec_toml(args.robot, args.hand), end="")
        return 0
    print(format_robot(assembly_of(args.robot)))
    return 0
