"""The command line's arguments: one set of budget options for every command that budgets,
the same flags and defaults as statics.BudgetOptions, and messages that name the flags."""

import argparse
import dataclasses
import re

import numpy as np
import pytest

import statics
from statics.cli.main import main
from statics.cli.parser import BUDGET_OPTIONS, OPTION_FLAGS, budget_options, build_parsers


def option_flags(parser: argparse.ArgumentParser) -> dict[str, str]:
    """The flags of the 'budget options' section of a command's --help, with their text."""
    text = parser.format_help()
    section = text.split(f"\n{BUDGET_OPTIONS}:\n")[1].split("\n\n")[0]
    return {
        m.group(1): line for line in section.splitlines() if (m := re.match(r"\s+(--[\w-]+)", line))
    }


def test_budget_and_sweep_take_the_same_budget_options():
    _, commands = build_parsers()
    budget, sweep = option_flags(commands["budget"]), option_flags(commands["sweep"])
    assert budget == sweep
    # Every option of BudgetOptions has its flag, and the deprecated alias is there too.
    fields = {f.name for f in dataclasses.fields(statics.BudgetOptions)}
    assert set(OPTION_FLAGS) == fields
    assert set(budget) == set(OPTION_FLAGS.values()) | {"--torque-aware"}


def test_the_flags_defaults_are_the_options_defaults(assemblies):
    _, commands = build_parsers()
    asm = assemblies["ur5_allegro"]
    for name, extra in (("budget", []), ("sweep", ["--samples", "3"])):
        args = commands[name].parse_args(extra)
        assert budget_options(args, asm) == statics.BudgetOptions()


def test_the_flags_set_every_option(assemblies):
    _, commands = build_parsers()
    asm = assemblies["ur5_allegro"]
    argv = "--mass 1.5 --task-wrench 0 0 -1 0 0 0 --model point --mu 0.7 --gamma 0.01 "
    argv += "--cone outer --edges 6 --objective max_margin --safety-factor 1.5 "
    argv += "--min-normal-force 0.2 --effort-limit elbow_joint=50 joint_1.0=0.5 "
    argv += "--capacity-direction 1 0 0 0 0 0 --allow-outside-limits"
    options = budget_options(commands["sweep"].parse_args(["--samples", "3", *argv.split()]), asm)
    limits = np.array(asm.effort_limits)
    names = statics.torque_budget(asm, asm.q_grasp).joint_names
    limits[names.index("elbow_joint")], limits[names.index("joint_1.0")] = 50.0, 0.5
    expected = statics.BudgetOptions(
        object_mass=1.5,
        task_wrench=[0, 0, -1, 0, 0, 0],
        model="point",
        mu=0.7,
        gamma=0.0,  # no torsion in the point model
        cone="outer",
        edges=6,
        objective="max_margin",
        safety_factor=1.5,
        min_normal_force=0.2,
        effort_limits=limits,
        capacity_direction=[1, 0, 0, 0, 0, 0],
        allow_outside_limits=True,
    )
    assert options == expected
    b = statics.torque_budget(asm, asm.q_grasp, options=options)
    sources = dict(zip(b.joint_names, b.limits_source))
    assert sources["elbow_joint"] == sources["joint_1.0"] == "user override"
    assert sources["shoulder_pan_joint"] == asm.limits_source[0]  # unchanged: the robot's


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--safety-factor", "0.5"], "--safety-factor=0.5 is not allowed"),
        (["--mass", "-1"], "--mass=-1.0 is not allowed"),
        (["--mu", "-0.5"], "--mu=-0.5 is not allowed"),
        (["--edges", "2"], "--edges=2 is not allowed"),
        (["--effort-limit", "elbow"], "--effort-limit='elbow' is not allowed: JOINT=VALUE"),
        (["--effort-limit", "nope=3"], "unknown joint 'nope'"),
        (["--objective", "max_margin", "--torque-aware"], "--torque-aware=True"),
    ],
)
def test_messages_name_the_flags(capsys, argv, message):
    assert main(["budget", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_a_configuration_outside_the_limits_points_at_the_flag(tmp_path, capsys, assemblies):
    asm = assemblies["ur5_allegro"]
    Q = np.tile(asm.q_grasp, (2, 1))
    Q[1, 0] += 100.0
    path = tmp_path / "q.npy"
    np.save(path, Q)
    assert main(["sweep", "--q-file", str(path), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "pass --allow-outside-limits" in err and "allow_outside_limits=True" not in err
    assert main(["sweep", "--q-file", str(path), "--no-progress", "--allow-outside-limits"]) != 2
