"""Tools around specs: ``statics robot describe`` of models with no spec (an
example-robot-data name, a URDF file), ``statics robot init`` (its output accepted by
describe, then by budget once fingertips are chosen), the spec reference (docs/spec.md
lists exactly the keys the parser accepts), and a sweep with nothing to sample.
"""

from __future__ import annotations

import csv
import re
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from specfiles import SMALL_URDF, spec_of, write

import robots
from robots.spec import SPEC_KEYS
from statics.cli.main import main
from statics.exceptions import InvalidValueError, SpecError
from statics.manipulator.budget import BudgetStatus, torque_budget
from statics.manipulator.workspace import sample_configurations

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

REFERENCE = Path(__file__).resolve().parents[1] / "docs" / "spec.md"


def run(capsys, argv: list[str]) -> tuple[int, str, str]:
    status = main(argv)
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def test_describe_an_example_robot_data_name_with_no_spec(capsys):
    status, out, _ = run(capsys, ["robot", "describe", "ur3_gripper"])
    assert status == 0
    # joints with their types, ranges and URDF efforts (the UR3 URDF: 330 N m shoulder)
    row = next(line for line in out.splitlines() if line.startswith("shoulder_lift_joint"))
    assert "JointModelRY" in row and "[-3.14, 3.14]" in row and "330" in row and "urdf" in row
    # links with their collision geometry: the jaws are 5 x 20 x 50 mm boxes (half sides
    # 2.5, 10, 25 mm in the URDF)
    assert re.search(r"tool0\s+tool0_0\s+box 5 x 20 x 50 mm", out)
    assert "No fingertips" in out and re.search(r"tool0\s+end of a chain", out)


@pytest.fixture
def small_urdf(tmp_path) -> Path:
    path = tmp_path / "small.urdf"
    path.write_text(SMALL_URDF)
    return path


def test_describe_a_urdf_file_with_no_spec(capsys, small_urdf):
    status, out, _ = run(capsys, ["robot", "describe", str(small_urdf)])
    assert status == 0
    row = next(line for line in out.splitlines() if line.startswith("hinge"))
    assert "[0.5, 1]" in row and " 3 " in row  # the URDF's limits and effort
    assert re.search(r"tip\s+tip_0\s+sphere r = 10 mm", out)
    assert re.search(r"tip\s+collision sphere r = 10 mm\s+hinge", out)


def test_init_writes_a_spec_that_describe_accepts(capsys, tmp_path, small_urdf):
    status, text, _ = run(capsys, ["robot", "init", str(small_urdf)])
    assert status == 0
    spec = tomllib.loads(text)
    assert spec["parts"] == [
        {"urdf": str(small_urdf.resolve()), "xyz": [0.0] * 3, "rpy": [0.0] * 3}
    ]
    assert spec["limits"] == [
        {"joints": ["hinge"], "source": "urdf", "note": spec["limits"][0]["note"]}
    ]
    assert spec["configurations"]["q_grasp"] == {"hinge": 0.5}  # neutral 0, moved into [0.5, 1]
    assert "# [[fingertips]]" in text and '# frame = "tip"' in text
    path = tmp_path / "small.toml"
    path.write_text(text)
    status, out, _ = run(capsys, ["robot", "describe", str(path)])
    assert status == 0 and "urdf: URDF effort limits" in out and "No fingertips" in out
    assert robots.from_spec(robots.starter_spec(small_urdf)).effort_limits.tolist() == [3.0]


def chosen_fingertips(text: str) -> str:
    """``statics robot init``'s text with its commented fingertip candidates uncommented."""
    lines, inside = [], False
    for line in text.splitlines():
        if line == "# [[fingertips]]":
            inside = True
        elif inside and (line == "#" or not line.startswith("# ")):
            inside = False
        lines.append(line[2:] if inside else line)
    return "\n".join(lines) + "\n"


def test_init_output_budgets_once_fingertips_are_chosen(capsys, tmp_path):
    status, text, _ = run(capsys, ["robot", "init", "allegro_right_hand"])
    assert status == 0
    bare = robots.load(write(tmp_path / "bare.toml", tomllib.loads(text)))
    with pytest.raises(InvalidValueError, match="add \\[\\[fingertips\\]\\]"):
        torque_budget(bare, bare.q_grasp)
    chosen = tomllib.loads(chosen_fingertips(text))
    assert [t["frame"] for t in chosen["fingertips"]] == [
        "link_3.0_tip",
        "link_15.0_tip",
        "link_7.0_tip",
        "link_11.0_tip",
    ]
    chosen["configurations"] = spec_of("allegro")["configurations"]
    path = write(tmp_path / "mine.toml", chosen)
    status, out, _ = run(capsys, ["budget", "--robot", str(path)])
    assert status == 0 and "Status: OK" in out
    mine = robots.load(path)
    b = torque_budget(mine, mine.q_grasp)
    assert b.status is BudgetStatus.OK
    np.testing.assert_array_equal(mine.effort_limits, 15.0)  # the URDF's, flagged
    # the torques: rnea with minus each contact wrench on its finger link
    model, data = mine.model, mine.model.createData()
    pin.forwardKinematics(model, data, b.q)
    fext = pin.StdVec_Force()
    for _ in range(model.njoints):
        fext.append(pin.Force.Zero())
    for c in b.contacts:
        joint = model.frames[model.getFrameId(c.frame)].parentJoint
        fext[joint] += data.oMi[joint].actInv(
            c.wMc.act(pin.Force(-(b.options.model.basis @ c.force)))
        )
    zero = np.zeros(model.nv)
    np.testing.assert_allclose(b.tau, pin.rnea(model, data, b.q, zero, zero, fext), atol=1e-9)


def test_init_with_a_hand_prefixes_clashing_names_and_locks_a_free_base(capsys, tmp_path):
    status, text, _ = run(capsys, ["robot", "init", "so101", "--hand", "so101"])
    assert status == 0
    spec = tomllib.loads(text)
    assert spec["parts"][1]["prefix"] == "hand_"
    assert spec["locked"] == {"joints": ["root_joint", "hand_root_joint"]}
    path = tmp_path / "two.toml"
    path.write_text(text)
    status, out, _ = run(capsys, ["robot", "describe", str(path)])
    assert status == 0 and "hand_gripper" in out and "root_joint" not in out.split("link")[0]
    status, text, _ = run(capsys, ["robot", "init", "ur5", "--hand", "allegro_left_hand"])
    spec = tomllib.loads(text)
    assert spec["parts"][1] == {
        "robot": "allegro_left_hand",
        "parent_frame": "tool0",
        "xyz": [0.0] * 3,
        "rpy": [0.0] * 3,
    }
    assert robots.from_spec(spec).model.nq == 6 + 16


def documented_keys(text: str) -> dict[str, tuple[str, ...]]:
    """The keys docs/spec.md lists, by table (``""`` the top level): the first column of
    the tables under each ``## Top level`` or ``## `[table]``` heading."""
    keys: dict[str, list[str]] = {}
    table = None
    for line in text.splitlines():
        heading = re.match(r"## (Top level|`\[+(\w+)\]+`)$", line)
        if heading:
            table = "" if heading.group(1) == "Top level" else heading.group(2)
            keys[table] = []
        elif line.startswith("## "):
            table = None
        elif table is not None and (row := re.match(r"\| `(\w+)` \|", line)):
            keys[table].append(row.group(1))
    return {name: tuple(found) for name, found in keys.items()}


def test_the_reference_lists_every_key_the_parser_accepts():
    documented = documented_keys(REFERENCE.read_text())
    assert {k: sorted(v) for k, v in documented.items()} == {
        k: sorted(v) for k, v in SPEC_KEYS.items()
    }


def test_the_reference_check_fails_on_a_key_it_does_not_list():
    text = REFERENCE.read_text().replace("| `prefix` |", "| prefix |")
    assert set(documented_keys(text)["parts"]) == set(SPEC_KEYS["parts"]) - {"prefix"}


@pytest.mark.parametrize("table", sorted(SPEC_KEYS))
def test_the_parser_refuses_every_key_outside_spec_keys(tmp_path, table):
    """SPEC_KEYS is what the parser checks against: an extra key is refused, and the
    message lists exactly SPEC_KEYS[table]."""
    spec = spec_of("so101")
    target = {
        "": spec,
        "parts": spec["parts"][0],
        "locked": spec["locked"],
        "fingertips": spec["fingertips"][0],
        "limits": spec["limits"][0],
        "configurations": spec["configurations"],
        "placement": spec.setdefault("placement", {"fingertips": ["fixed_jaw"]}),
    }[table]
    target["zz_extra"] = 1
    with pytest.raises(SpecError, match="unknown key") as caught:
        robots.parse_spec(write(tmp_path / "extra.toml", spec))
    assert caught.value.allowed == ", ".join(SPEC_KEYS[table])


def test_a_sweep_with_nothing_to_sample_says_what_could_be(capsys):
    status, out, err = run(capsys, ["sweep", "--robot", "allegro", "--samples", "20"])
    assert status == 2 and out == "" and err.count("\n") == 1
    assert "--joints" in err and "joint_0.0" in err and "joint_15.0" in err
    allegro = robots.load("allegro")
    with pytest.raises(InvalidValueError, match=r"one or more of joint_0\.0, joint_1\.0"):
        sample_configurations(allegro.model, allegro.collision_model, allegro.q_grasp, [], 20)


def test_a_sweep_of_a_hand_on_a_fixed_base_samples_the_joints_given(capsys, tmp_path):
    out_csv = tmp_path / "out.csv"
    argv = ["sweep", "--robot", "allegro", "--samples", "5", "--joints", "joint_0.0"]
    status, out, _ = run(capsys, [*argv, "--no-progress", "--out", str(out_csv)])
    assert status in (0, 1) and "5 configurations of joint_0.0 (seed 0)" in out
    with out_csv.open() as stream:
        rows = list(csv.DictReader(stream))
    assert len(rows) == 5 and len({row["q:joint_0.0"] for row in rows}) == 5
