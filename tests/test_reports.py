"""Reports: the budget's JSON document (``TorqueBudget.to_dict``) reproduces the budget
from its own inputs, is what ``statics budget --json`` writes, and is documented field by
field in docs/budget-json.md; the text report is built from the same budget."""

import json
from pathlib import Path

import numpy as np
import pytest

import robots
from statics.cli.main import main
from statics.cli.report import format_budget
from statics.manipulator.budget import BUDGET_SCHEMA, BudgetOptions, read_inputs, torque_budget

DOC = Path(__file__).resolve().parents[1] / "docs" / "budget-json.md"


def rebuild(document):
    """``torque_budget`` called with the document's inputs only."""
    inputs = read_inputs(document["inputs"])
    return torque_budget(robots.load(inputs.robot), inputs.q, inputs.held, inputs.options)


def without_timings(document):
    return {k: v for k, v in document.items() if k != "timings_s"}


@pytest.mark.parametrize(
    "options",
    [
        {},
        {"objective": "torque_aware", "object_mass": 0.5, "model": "point", "mu": 0.8},
        {"task_wrench": [0, 0, -1, 0, 0.01, 0], "capacity_direction": [1, 0, 0, 0, 0, 0]},
        {"cone": "outer", "edges": 6, "effort_limits": "weak"},
        {"objective": "max_margin", "safety_factor": 1.5, "min_normal_force": 0.2},
    ],
)
def test_the_document_reproduces_the_budget(assemblies, options):
    asm = assemblies["ur5_allegro"]
    if options.get("effort_limits") == "weak":
        options = options | {"effort_limits": np.array(asm.effort_limits) * 0.5}
    b = torque_budget(asm, asm.q_grasp, **options)
    document = json.loads(json.dumps(b.to_dict(), allow_nan=False))
    assert document["schema"] == BUDGET_SCHEMA == "grasp-statics.budget/2"
    assert BudgetOptions.from_dict(document["inputs"]) == b.options
    again = rebuild(document)
    np.testing.assert_allclose(again.tau, b.tau, rtol=0, atol=1e-12)
    assert without_timings(again.to_dict()) == without_timings(b.to_dict())


def test_a_changed_input_gives_another_document(assemblies):
    """The comparison above can fail: one changed input changes the document."""
    asm = assemblies["ur5_allegro"]
    document = torque_budget(asm, asm.q_grasp).to_dict()
    document["inputs"]["mu"] = 0.4
    assert without_timings(rebuild(document).to_dict()) != without_timings(document)


def test_cli_json_is_exactly_to_dict(assemblies, tmp_path, capsys):
    path = tmp_path / "budget.json"
    assert main(["budget", "--mass", "0.4", "--torque-aware", "--json", str(path)]) == 0
    written = json.loads(path.read_text())
    asm = assemblies["ur5_allegro"]
    expected = torque_budget(asm, asm.q_grasp, object_mass=0.4, objective="torque_aware")
    assert without_timings(written) == json.loads(json.dumps(without_timings(expected.to_dict())))
    assert set(written["timings_s"]) == set(expected.timings)
    fingers = {t.name: t.joints for t in asm.fingertips}
    assert format_budget(expected, fingers) in capsys.readouterr().out


def test_cli_json_with_an_object_adds_only_the_closing_block(tmp_path, capsys):
    path = tmp_path / "budget.json"
    main(["budget", "--object", "sphere:0.045", "--json", str(path)])
    written = json.loads(path.read_text())
    closing = written.pop("closing")
    assert set(closing) == {"status", "q", "fingers", "link_contacts"}
    assert written["inputs"]["q"] == closing["q"]
    again = rebuild(written)
    assert without_timings(again.to_dict()) == without_timings(written)
    capsys.readouterr()


def field_names(value, prefix=""):
    """Every key of a document, nested keys as ``parent.child`` too."""
    names = set()
    if isinstance(value, dict):
        for key, item in value.items():
            names.add(key)
            names |= field_names(item, key)
    elif isinstance(value, list) and value and isinstance(value[0], dict):
        names |= field_names(value[0], prefix)
    return names


def test_every_field_is_documented(assemblies):
    asm = assemblies["ur5_allegro"]
    document = torque_budget(asm, asm.q_grasp).to_dict()
    document["closing"] = {"status": "", "q": [], "fingers": [{}], "link_contacts": []}
    text = DOC.read_text()
    undocumented = {name for name in field_names(document) if f"`{name}`" not in text}
    undocumented -= set(document["timings_s"])  # step names, listed in `timings_s`
    assert not undocumented
    assert "`not_a_field`" not in text  # the check would see a missing field


def test_text_report_of_the_default_budget(assemblies):
    asm = assemblies["ur5_allegro"]
    b = torque_budget(asm, asm.q_grasp)
    text = format_budget(b, {t.name: t.joints for t in asm.fingertips})
    assert text.startswith("Torque budget: ur5_allegro holding a 0.300 kg object (sphere")
    assert "4 soft contacts, mu = 0.5, gamma = 0.005 m, inner 8-edge cones\n" in text
    assert "Forces: min-norm, in the cones of mu/S and gamma/S, safety factor S = 2\n" in text
    p = b.held.wMo.translation
    assert f"Object centre in the world frame: [{p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}] m" in text
    assert f"q (model order, rad or m): [{b.q[0]:.3f}, " in text
    # Joints grouped under their finger's name, the arm first; a "source" column.
    lines = text.splitlines()
    header = next(line for line in lines if line.startswith("  joint "))
    assert header.split()[-2:] == ["use", "source"]
    for finger, joint in (("arm", "shoulder_pan_joint"), ("thumb finger", "joint_12.0")):
        at = lines.index(f"{finger}:")
        assert lines[at + 1].split()[0] == joint
    # The middle finger carries nothing at the default grasp: "unloaded", not a 0.000 slack.
    middle = next(line for line in lines if line.split()[:2] == ["middle", "link_7.0_tip"])
    assert b.contacts[1].unloaded and middle.split()[-1] == "unloaded"
    assert sum(c.unloaded for c in b.contacts) == 1
    assert "joint headroom" in text and "normal slack [N]" in text
    assert "Capacity: " in text and "chosen for the load in the cones of mu/S, S = 2," in text
    assert "positive along\neach joint's axis" in text
    assert "Status: OK" in text
