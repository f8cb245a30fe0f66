"""``statics robot describe``: a robot's joints, limits, fingertips and frames."""

from __future__ import annotations

import argparse

import robots
from statics.cli.report import format_robot


def run(args: argparse.Namespace) -> int:
    """Print the description of ``args.robot``."""
    print(format_robot(robots.load(args.robot)))
    return 0
