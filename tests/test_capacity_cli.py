"""``statics capacity``: the printed table, the margins and the JSON are
``statics.wrench_capacity``'s; exit codes 0 / 1 / 2 / 3; the picture draws the force
polytope; an object bolted to the robot gets the rigid contact model by default, and
its force slice is the arm's force polytope (checked in closed form from Pinocchio's
Jacobian, and against pycapacity where it is installed); docs/capacity-json.md
documents every field of the document."""

import base64
import dataclasses
import json
import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import umsgpack
from scipy.spatial import ConvexHull

import robots
import statics
from statics.cli.common import capacity_exit_status, json_text
from statics.cli.main import main
from statics.cli.parser import budget_options, build_parsers
from statics.manipulator.budget import read_inputs
from statics.manipulator.wrench_capacity import AXES, AXIS_LABELS, CAPACITY_SCHEMA
from statics.pictures.capacity import POLYTOPE_LENGTH, polytope_scale
from statics.pictures.viz import Scene

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "capacity-json.md"
PAYLOAD = str(ROOT / "robots" / "specs" / "examples" / "panda_payload.toml")
ROW = re.compile(r"^([+-][FM][xyz])\s+(\S+)(?: (N m|N))?\s+(.+)$")


def axes_table(text: str) -> dict[str, tuple[float, str, str]]:
    """The printed axes table: label -> (value, unit, what binds)."""
    rows = {}
    for line in text.splitlines():
        match = ROW.match(line)
        if match:
            label, value, unit, binding = match.groups()
            rows[label] = (float("nan") if value == "-" else float(value), unit, binding)
    return rows


def margin_lines(text: str, part: str) -> tuple[float, np.ndarray]:
    """The printed margin [N or N m] and weakest direction of ``part`` ("Force", "Torque")."""
    value = float(re.search(rf"^{part} margin: ([\d.]+)", text, re.M).group(1))
    after = text[text.index(f"{part} margin:") :]
    weakest = re.search(r"weakest direction \(world\): \[([^\]]+)\]", after).group(1)
    return value, np.array([float(v) for v in weakest.split(",")])


def without_timings(document):
    return {k: v for k, v in document.items() if k != "timings_s"}


def page_commands(page: str) -> list[dict]:
    """The scene commands a meshcat page replays, decoded."""
    blobs = re.findall(r'fetch\("data:application/octet-binary;base64,([^"]+)"\)', page)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


def test_the_printed_numbers_are_wrench_capacitys(assemblies, capsys):
    asm = assemblies["panda"]
    assert main(["capacity", "--robot", "panda"]) == 0
    text = capsys.readouterr().out
    c = statics.wrench_capacity(asm, asm.q_grasp)
    rows = axes_table(text)
    assert list(rows) == list(AXIS_LABELS)
    for i, label in enumerate(AXIS_LABELS):
        value, unit, binding = rows[label]
        assert value == pytest.approx(c.axes.value[i], abs=5e-4)
        assert unit == ("N" if i < 6 else "N m")
        assert binding == c.axes.capacity(i).binding
    for part, margin in (("Force", c.force_margin), ("Torque", c.torque_margin)):
        value, weakest = margin_lines(text, part)
        assert value == pytest.approx(margin.value, abs=5e-4)
        np.testing.assert_allclose(weakest, margin.weakest, atol=5e-4)
    assert text.startswith("Wrench capacity: panda holding a 0.300 kg object (cube 50.0 mm)")
    assert "2 soft contacts, mu = 0.5, gamma = 0.005 m, inner 8-edge cones\n" in text
    assert "safety factor S = 2" in text
    assert f"Status: HELD  least utilisation u* = {c.utilisation:.3f} " in text
    assert re.search(r"^Computed in [\d.]+ ms \(inputs ", text, re.M)


def test_the_budget_options_reach_the_capacity(assemblies, capsys):
    """The shared flags: a changed option changes the numbers as the library's own call."""
    asm = assemblies["panda"]
    argv = ["--mass", "1.0", "--mu", "0.8", "--safety-factor", "1.5", "--edges", "6"]
    assert main(["capacity", "--robot", "panda", *argv]) == 0
    rows = axes_table(capsys.readouterr().out)
    options = {"object_mass": 1.0, "mu": 0.8, "safety_factor": 1.5, "edges": 6}
    c = statics.wrench_capacity(asm, asm.q_grasp, **options)
    default = statics.wrench_capacity(asm, asm.q_grasp)
    got = np.array([rows[label][0] for label in AXIS_LABELS])
    np.testing.assert_allclose(got, c.axes.value, atol=5e-4)
    assert np.abs(c.axes.value - default.axes.value).max() > 1.0  # the flags did something


def test_capacity_takes_the_budget_options_group():
    _, commands = build_parsers()

    def section(name):
        text = commands[name].format_help()
        return text.split("\nbudget options:\n")[1].split("\n\n")[0]

    assert section("capacity") == section("budget") == section("sweep")


def test_json_is_to_dict_and_reproduces_the_capacity(assemblies, tmp_path, capsys):
    asm = assemblies["panda"]
    path = tmp_path / "capacity.json"
    assert main(["capacity", "--robot", "panda", "--mass", "0.5", "--json", str(path)]) == 0
    assert f"Wrote {path}" in capsys.readouterr().out
    written = json.loads(path.read_text())
    assert written["schema"] == CAPACITY_SCHEMA == "grasp-statics.capacity/1"
    expected = statics.wrench_capacity(asm, asm.q_grasp, object_mass=0.5)
    assert without_timings(written) == json.loads(json_text(without_timings(expected.to_dict())))
    assert set(written["timings_s"]) == set(expected.timings)
    inputs = read_inputs(written["inputs"])
    again = statics.wrench_capacity(
        robots.load(inputs.robot), inputs.q, inputs.held, inputs.options
    )
    assert without_timings(json.loads(json_text(again.to_dict()))) == without_timings(written)


def test_json_to_stdout_is_the_document_alone(assemblies, capsys):
    asm = assemblies["panda"]
    assert main(["capacity", "--robot", "panda", "--json", "-"]) == 0
    out, err = capsys.readouterr()
    document = json.loads(out)  # stdout is the JSON document and nothing else
    expected = statics.wrench_capacity(asm, asm.q_grasp).to_dict()
    assert without_timings(document) == json.loads(json_text(without_timings(expected)))
    assert err.startswith("Wrench capacity: panda") and "Force margin:" in err


def test_budget_json_to_stdout_too(assemblies, capsys):
    asm = assemblies["panda"]
    assert main(["budget", "--robot", "panda", "--json", "-"]) == 0
    out, err = capsys.readouterr()
    expected = statics.torque_budget(asm, asm.q_grasp).to_dict()
    assert without_timings(json.loads(out)) == json.loads(json_text(without_timings(expected)))
    assert err.startswith("Torque budget: panda") and "Wrote" not in err


def test_a_load_not_held_exits_1_with_strict_json(assemblies, tmp_path, capsys):
    path = tmp_path / "capacity.json"
    argv = ["capacity", "--robot", "panda", "--mass", "50", "--json", str(path)]
    assert main(argv) == 1
    text = capsys.readouterr().out
    c = statics.wrench_capacity(assemblies["panda"], assemblies["panda"].q_grasp, object_mass=50)
    assert c.status is statics.WrenchStatus.NOT_HELD and c.utilisation > 1.0
    assert "Status: NOT_HELD" in text and "Force margin: 0 N" in text
    rows = axes_table(text)
    assert np.isnan(rows["+Fx"][0]) and rows["+Fx"][2] == "no load can be held"
    document = json.loads(path.read_text(), parse_constant=pytest.fail)  # no NaN, no Infinity
    assert document["status"] == "NOT_HELD"
    assert document["torque_margin"]["weakest_direction"] is None
    assert document["force_margin"]["lower"] is None and document["force_margin"]["value"] == 0.0


def test_a_fork_that_cannot_squeeze_holds_nothing(capsys):
    """ur3_fork: no joint squeezes its rigid pads, so no forces in the cones hold the box
    (the budget says SLIPS): u* is inf, every margin 0, and the exit status 1."""
    fork = str(ROOT / "robots" / "specs" / "examples" / "ur3_fork.toml")
    assert main(["capacity", "--robot", fork]) == 1
    text = capsys.readouterr().out
    c = statics.wrench_capacity(robots.load(fork), robots.load(fork).q_grasp)
    assert c.status is statics.WrenchStatus.NOT_HELD and c.utilisation == np.inf
    assert "u* = inf: no forces in the cones hold the object" in text
    assert "Force margin: 0 N: some extra force" in text and c.force_margin.value == 0.0
    assert "Torque margin: 0 N m: some extra torque" in text


def test_undecided_results_exit_3(assemblies):
    """The exit status of an LP that failed: a margin or an axis undecided (the result's
    own fields replaced, as a solver that stopped would leave them)."""
    asm = assemblies["panda"]
    c = statics.wrench_capacity(asm, asm.q_grasp)
    assert capacity_exit_status(c) == 0
    undecided_margin = dataclasses.replace(
        c, torque_margin=dataclasses.replace(c.torque_margin, status=None)
    )
    assert capacity_exit_status(undecided_margin) == 3
    failed = (statics.CapacityStatus.SOLVER_FAILED, *c.axes.status[1:])
    undecided_axis = dataclasses.replace(c, axes=dataclasses.replace(c.axes, status=failed))
    assert capacity_exit_status(undecided_axis) == 3
    assert (
        capacity_exit_status(dataclasses.replace(c, status=statics.WrenchStatus.SOLVER_FAILED)) == 3
    )
    not_held = dataclasses.replace(undecided_margin, status=statics.WrenchStatus.NOT_HELD)
    assert capacity_exit_status(not_held) == 1  # decided: not held, whatever else failed


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--robot", "nope"], "unknown robot"),
        (["--edges", "2"], "--edges=2 is not allowed"),
        (["--robot", "panda", "--q", "0.1", "0.2"], "--q has shape (2,); expected (9)"),
        (["--robot", "panda", "--safety-factor", "0.5"], "--safety-factor=0.5 is not allowed"),
        (["--robot", PAYLOAD, "--model", "soft"], "--model='soft' is not allowed: 'rigid'"),
        (["--robot", "panda", "--q-file", "/nonexistent/q.csv"], "--q-file '/nonexistent/q.csv'"),
        (["--robot", "panda", "--json", "/nonexistent/c.json"], "--json '/nonexistent/c.json'"),
    ],
)
def test_bad_input_exits_2_with_one_line(capsys, argv, message):
    assert main(["capacity", *argv]) == 2
    out, err = capsys.readouterr()
    assert err.startswith("statics capacity: error: ") and err.count("\n") == 1
    assert message in err, err
    assert "Wrench capacity" not in out  # refused before any work


def test_q_and_q_file_set_the_configuration(assemblies, tmp_path, capsys):
    asm = assemblies["panda"]
    q = np.array(asm.q_grasp)
    q[0] += 0.3
    c = statics.wrench_capacity(asm, q)
    assert main(["capacity", "--robot", "panda", "--q", *map(str, q)]) == 0
    by_values = axes_table(capsys.readouterr().out)
    csv = tmp_path / "q.csv"
    csv.write_text(f"panda_joint1\n{float(q[0])!r}\n")  # the other joints keep q_grasp
    assert main(["capacity", "--robot", "panda", "--q-file", str(csv)]) == 0
    by_file = axes_table(capsys.readouterr().out)
    for i, label in enumerate(AXIS_LABELS):
        assert by_values[label][0] == pytest.approx(c.axes.value[i], abs=5e-4)
        assert by_file[label] == by_values[label]
    two = tmp_path / "two.npy"
    np.save(two, np.tile(q, (2, 1)))
    assert main(["capacity", "--robot", "panda", "--q-file", str(two)]) == 2
    assert "a file of one configuration" in capsys.readouterr().err
    with pytest.raises(SystemExit):  # argparse: one configuration source at most
        main(["capacity", "--robot", "panda", "--q", *map(str, q), "--q-file", str(csv)])
    capsys.readouterr()


def closed_form_extents(asm: robots.Assembly, held, mass: float) -> np.ndarray:
    """The extents along the force and torque axes of an object bolted at one frame, from
    Pinocchio alone: the robot applies ``F_r = -(w_g + y e)`` (world axes, at the frame),
    so ``tau(y) = g(q) - J^T w_g - y J^T e`` (J the frame's LOCAL_WORLD_ALIGNED Jacobian)
    and the extent is the largest y >= 0 with every ``|tau_j(y)| <= limit_j``."""
    model, data, q = asm.model, asm.model.createData(), asm.q_grasp
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    frame = model.getFrameId(held.contacts[0].frame)
    np.testing.assert_allclose(data.oMf[frame].homogeneous, held.wMo.homogeneous, atol=1e-12)
    J = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)
    limits = np.asarray(asm.effort_limits)
    w_g = np.array([0.0, 0.0, -mass * 9.81, 0.0, 0.0, 0.0])
    a = pin.computeGeneralizedGravity(model, data, q) - J.T @ w_g
    extents = []
    for e in AXES:
        b = -J.T @ e
        moving = np.abs(b) > 1e-12
        bound = np.where(b > 0, limits, -limits)
        extents.append(np.min((bound - a)[moving] / b[moving]))
    return np.array(extents)


def test_a_bolted_object_gets_the_rigid_model_by_default(tmp_path, capsys):
    asm = robots.load(PAYLOAD)
    _, commands = build_parsers()
    assert (
        budget_options(commands["capacity"].parse_args(["--robot", PAYLOAD]), asm).model.value
        == "rigid"
    )
    assert (
        budget_options(
            commands["budget"].parse_args(["--robot", "panda"]), robots.load("panda")
        ).model.value
        == "soft"
    )
    path = tmp_path / "payload.json"
    assert main(["capacity", "--robot", PAYLOAD, "--json", str(path)]) == 0
    text = capsys.readouterr().out
    assert "Contact model rigid: the object is bolted to the robot at payload" in text
    document = json.loads(path.read_text())
    assert (
        document["inputs"]["contact_model"] == "rigid" and document["inputs"]["object"]["attached"]
    )
    c = statics.wrench_capacity(asm, asm.q_grasp, model="rigid")
    expected = closed_form_extents(asm, c.held, 0.3)
    np.testing.assert_allclose(c.axes.value, expected, rtol=1e-9, atol=1e-9)
    got = [axes_table(text)[label][0] for label in AXIS_LABELS]
    np.testing.assert_allclose(got, expected, atol=5e-4)
    # The budget too: rigid by default, said in its header, and --model rigid the same.
    assert main(["budget", "--robot", PAYLOAD]) == 0
    budget = capsys.readouterr().out
    assert "Contact model rigid: the object is bolted to the robot" in budget
    assert "attachment  frame" in budget and "friction use" not in budget
    assert main(["budget", "--robot", PAYLOAD, "--model", "point"]) == 2
    assert "--model='point' is not allowed" in capsys.readouterr().err


def test_the_force_slice_of_a_bolted_object_is_pycapacitys_force_polytope():
    pycapacity = pytest.importorskip("pycapacity.robot")
    asm = robots.load(PAYLOAD)
    c = statics.wrench_capacity(asm, asm.q_grasp, model="rigid")
    P = c.force_polytope()
    model, data, q = asm.model, asm.model.createData(), asm.q_grasp
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    frame = model.getFrameId(c.held.contacts[0].frame)
    arm = [model.joints[model.getJointId(f"panda_joint{i}")].idx_v for i in range(1, 8)]
    J = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)[:3, arm]
    limits = np.asarray(asm.effort_limits)[arm]
    g = pin.computeGeneralizedGravity(model, data, q)[arm]
    # pycapacity's set is the force the arm applies, F_r = -(w_g + F), with g(q) as bias.
    applied = pycapacity.force_polytope(J, limits, -limits, g).vertices.T
    extra = -applied - np.array([0.0, 0.0, -0.3 * 9.81])
    assert len(extra) == len(P.vertices)
    np.testing.assert_allclose(np.sort(extra, axis=0), np.sort(P.vertices, axis=0), atol=1e-6)


def test_the_picture_draws_the_force_polytope(tmp_path, capsys):
    html = tmp_path / "capacity.html"
    assert main(["capacity", "--robot", PAYLOAD, "--html", str(html)]) == 0
    out = capsys.readouterr().out
    assert f"Wrote {html}" in out and "Force polytope: 10 vertices" in out
    page = html.read_text()
    asm = robots.load(PAYLOAD)
    c = statics.wrench_capacity(asm, asm.q_grasp, model="rigid")
    P = c.force_polytope()
    s = polytope_scale(P)
    assert np.max(np.linalg.norm(s * P.vertices, axis=1)) == pytest.approx(POLYTOPE_LENGTH)
    meshes = [
        m for m in page_commands(page)
        if m["type"] == "set_object" and m["path"].endswith("polytopes/force_polytope/faces")
    ]  # fmt: skip
    assert len(meshes) == 1
    position = meshes[0]["object"]["geometries"][0]["data"]["attributes"]["position"]
    drawn = np.frombuffer(position["array"].data, dtype=np.float32).reshape(-1, 3)
    expected = c.held.wMo.translation + s * P.vertices  # every corner is a polytope vertex
    assert np.abs(drawn[:, None, :] - expected[None]).max(axis=2).min(axis=1).max() < 1e-6
    assert len(np.unique(np.round(drawn, 6), axis=0)) == len(P.vertices)
    m = c.force_margin
    assert f"weakest {m.value:.1f} N" in page and f"+Fz {c.axes.value[4]:.1f} N" in page
    assert f"{1e3 * s:.3g} mm per N" in page and "force polytope" in page
    assert f"force margin {m.value:.1f} N" in page  # the title
    # The budget's own picture is there too: the attachment's force, labelled.
    assert 'data-node="payload"' in page and "(bolted)" in page


def test_scene_polytope_draws_faces_and_the_cube_s_twelve_edges():
    cube = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=float)
    hull = ConvexHull(cube)
    scene = Scene()
    scene.add_polytope("cube", cube + 2.0, hull.simplices)
    commands = page_commands(scene.to_html())
    edges = next(m for m in commands if m["path"].endswith("polytopes/cube/edges"))
    points = edges["object"]["geometries"][0]["data"]["attributes"]["position"]
    segments = np.frombuffer(points["array"].data, dtype=np.float32).reshape(-1, 2, 3)
    assert len(segments) == 12  # a cube's edges, none across its square faces
    lengths = np.linalg.norm(segments[:, 1] - segments[:, 0], axis=1)
    np.testing.assert_allclose(lengths, 1.0, atol=1e-6)
    np.testing.assert_allclose(scene.drawn_points.min(axis=0), [2.0, 2.0, 2.0])
    scene.add_polytope("cube", cube, hull.simplices, max_edges=11)  # replaced, shaded only
    paths = [m["path"] for m in page_commands(scene.to_html()) if m["type"] == "set_object"]
    assert any(p.endswith("polytopes/cube/faces") for p in paths)
    assert not any(p.endswith("polytopes/cube/edges") for p in paths)


def field_names(value):
    """Every key of a document, nested keys too."""
    names = set()
    if isinstance(value, dict):
        for key, item in value.items():
            names.add(key)
            names |= field_names(item)
    elif isinstance(value, list) and value and isinstance(value[0], dict):
        names |= field_names(value[0])
    return names


def test_every_field_is_documented(assemblies):
    asm = assemblies["panda"]
    document = statics.wrench_capacity(asm, asm.q_grasp).to_dict()
    text = DOC.read_text()
    inputs = set(field_names(document["inputs"]))  # documented in docs/budget-json.md
    budget_doc = (ROOT / "docs" / "budget-json.md").read_text()
    assert all(f"`{name}`" in budget_doc or f"`object.{name}`" in budget_doc for name in inputs)
    undocumented = {name for name in field_names(document) - inputs if f"`{name}`" not in text}
    undocumented -= set(document["timings_s"])  # step names, listed in `timings_s`
    assert not undocumented
    assert all(f"`{step}`" in text for step in document["timings_s"])
    assert "`not_a_field`" not in text  # the check would see a missing field
