"""Trajectory files (CSV, NPY): parsing, typed errors with row numbers; result CSV; plots; CLI."""

import numpy as np
import pytest
from PIL import Image

import statics
from statics.cli.main import main
from statics.exceptions import FileFormatError
from statics.manipulator.trajectory import read_result_csv, read_trajectory, write_result_csv
from statics.pictures.plots import trajectory_plot, workspace_plot

ROBOT = "ur5_allegro"


def write(tmp_path, text, name="q.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_csv_sets_the_named_joints_and_keeps_the_others(assemblies, tmp_path):
    assembly = assemblies[ROBOT]
    path = write(tmp_path, "elbow_joint,time,joint_1.0\n0.5,0.0,0.2\n0.6,0.1,0.3\n")
    trajectory = read_trajectory(path, assembly.model, assembly.q_grasp)
    model = assembly.model
    elbow = model.idx_qs[model.getJointId("elbow_joint")]
    finger = model.idx_qs[model.getJointId("joint_1.0")]
    np.testing.assert_array_equal(trajectory.time, [0.0, 0.1])
    np.testing.assert_array_equal(trajectory.Q[:, elbow], [0.5, 0.6])
    np.testing.assert_array_equal(trajectory.Q[:, finger], [0.2, 0.3])
    others = np.setdiff1d(np.arange(model.nq), [elbow, finger])
    np.testing.assert_array_equal(
        trajectory.Q[:, others], np.tile(assembly.q_grasp, (2, 1))[:, others]
    )
    assert trajectory.joints == ("elbow_joint", "joint_1.0")


@pytest.mark.parametrize(
    ("text", "row", "match"),
    [
        ("", 1, "no header"),
        ("elbow_joint,,t\n1,2,3\n", 1, "empty name"),
        ("elbow_jiont\n0.1\n", 1, "did you mean 'elbow_joint'"),
        ("elbow_joint,elbow_joint\n0.1,0.2\n", 1, "more than once"),
        ("elbow_joint\n", 2, "no configuration rows"),
        ("t,elbow_joint\n0,0.1\n1,0.2,0.3\n", 3, "3 columns; the header has 2"),
        ("t,elbow_joint\n0,0.1\n1,nan\n", 3, "NaN"),
        ("t,elbow_joint\n0,abc\n", 2, "not a number"),
    ],
)
def test_bad_csv_files_name_the_row(assemblies, tmp_path, text, row, match):
    assembly = assemblies[ROBOT]
    with pytest.raises(FileFormatError, match=match) as error:
        read_trajectory(write(tmp_path, text), assembly.model, assembly.q_grasp)
    assert error.value.row == row
    assert f"row {row}" in str(error.value)


def test_npy_trajectories(assemblies, tmp_path):
    assembly = assemblies[ROBOT]
    Q = np.tile(assembly.q_grasp, (3, 1))
    np.save(tmp_path / "q.npy", Q)
    np.testing.assert_array_equal(
        read_trajectory(tmp_path / "q.npy", assembly.model, assembly.q_grasp).Q, Q
    )
    Q[1, 2] = np.inf
    np.save(tmp_path / "bad.npy", Q)
    with pytest.raises(FileFormatError, match="row 1"):
        read_trajectory(tmp_path / "bad.npy", assembly.model, assembly.q_grasp)
    np.save(tmp_path / "short.npy", Q[:, :5])
    with pytest.raises(FileFormatError, match=r"expected \(N >= 1, 22\)"):
        read_trajectory(tmp_path / "short.npy", assembly.model, assembly.q_grasp)


@pytest.fixture(scope="module")
def small_sweep(assemblies):
    assembly = assemblies[ROBOT]
    rng = np.random.default_rng(5)
    Q = np.tile(assembly.q_grasp, (30, 1))
    Q[:, :6] += 0.4 * rng.normal(size=(30, 6))
    return Q, statics.sweep(assembly, Q, object_mass=0.8)


def test_result_csv_round_trips(assemblies, small_sweep, tmp_path):
    Q, result = small_sweep
    time = np.linspace(0.0, 2.9, 30)
    path = write_result_csv(
        tmp_path / "r.csv", result, time, Q, ["elbow_joint"], assemblies[ROBOT].model
    )
    columns = read_result_csv(path)
    np.testing.assert_array_equal(columns["time"], time)
    np.testing.assert_array_equal(columns["q:elbow_joint"], Q[:, 2])
    np.testing.assert_array_equal(columns["capacity_mass"], result.capacity)
    np.testing.assert_array_equal(columns["margin"], result.margin)
    np.testing.assert_array_equal(columns["object_z"], result.object_position[:, 2])
    for j, name in enumerate(result.joint_names):
        np.testing.assert_array_equal(columns[f"utilisation:{name}"], result.utilisation[:, j])
    assert list(columns["most_loaded_joint"]) == [result[i].most_loaded_joint for i in range(30)]
    assert set(columns["status"]) <= {s.value for s in statics.BudgetStatus}


def not_blank(path):
    """The PNG has many distinct colours and little of the page is one flat colour."""
    image = np.asarray(Image.open(path).convert("RGB")).reshape(-1, 3)
    colours, counts = np.unique(image, axis=0, return_counts=True)
    return len(colours) > 50 and counts.max() / len(image) < 0.97


def test_plots_are_written_and_not_blank(small_sweep, tmp_path):
    _, result = small_sweep
    assert not_blank(trajectory_plot(result, tmp_path / "t.png"))
    assert not_blank(workspace_plot(result, tmp_path / "w.png"))
    blank = tmp_path / "blank.png"
    Image.new("RGB", (400, 300), "white").save(blank)
    assert not not_blank(blank)


def test_plots_without_matplotlib_name_the_extra(small_sweep, tmp_path, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "matplotlib", None)
    with pytest.raises(statics.MissingDependencyError, match=r"grasp-statics\[plot\]"):
        trajectory_plot(small_sweep[1], tmp_path / "t.png")


def test_sweep_command_on_a_trajectory_and_on_samples(tmp_path, capsys):
    q_file = write(tmp_path, "time,elbow_joint\n0,1.0\n0.5,1.2\n1.0,1.4\n")
    out, plot = tmp_path / "r.csv", tmp_path / "r.png"
    code = main(
        [
            "sweep",
            "--q-file",
            str(q_file),
            "--mass",
            "1.0",
            "--out",
            str(out),
            "--plot",
            str(plot),
            "--no-progress",
        ]
    )
    text = capsys.readouterr().out
    assert code in (0, 1)
    assert "worst point: t = " in text and "smallest capacity" in text
    assert len(read_result_csv(out)["time"]) == 3 and not_blank(plot)
    code = main(
        [
            "sweep",
            "--samples",
            "20",
            "--seed",
            "2",
            "--out",
            str(out),
            "--plot",
            str(plot),
            "--no-progress",
        ]
    )
    assert code in (0, 1)
    assert len(read_result_csv(out)["index"]) == 20 and not_blank(plot)
    bad = write(tmp_path, "elbow_jiont\n1.0\n", "bad.csv")
    assert main(["sweep", "--q-file", str(bad), "--no-progress"]) == 2
    assert "did you mean 'elbow_joint'" in capsys.readouterr().err


def test_workspace_samples_are_within_limits_and_collision_free(assemblies):
    import pinocchio as pin

    from statics.manipulator.workspace import sample_configurations, self_collision_model

    assembly = assemblies[ROBOT]
    model, joints = assembly.model, ("shoulder_lift_joint", "elbow_joint")
    samples = sample_configurations(
        model, assembly.collision_model, assembly.q_grasp, joints, 25, 4
    )
    geometry = self_collision_model(model, assembly.collision_model, np.asarray(assembly.q_grasp))
    data, geometry_data = model.createData(), geometry.createData()
    for q in samples.Q:
        assert np.all(q >= model.lowerPositionLimit) and np.all(q <= model.upperPositionLimit)
        assert not pin.computeCollisions(model, data, geometry, geometry_data, q, True)
    assert samples.in_collision > 0  # some draws did collide and were left out
    again = sample_configurations(model, assembly.collision_model, assembly.q_grasp, joints, 25, 4)
    np.testing.assert_array_equal(again.Q, samples.Q)
    with pytest.raises(statics.UnknownNameError, match="elbow_joint"):
        sample_configurations(model, assembly.collision_model, assembly.q_grasp, ["elbow"], 5)


def test_csv_rows_are_read_in_blocks_and_a_bad_row_is_named_across_them(assemblies, tmp_path):
    """25,000 rows span three parsing blocks: every value comes back, and a NaN in the third
    block, or a word in the second, is named by its own row (1 = the header)."""
    assembly = assemblies[ROBOT]
    values = np.linspace(0.3, 1.9, 25_000)
    lines = ["elbow_joint"] + [repr(float(v)) for v in values]
    path = write(tmp_path, "\n".join(lines) + "\n")
    trajectory = read_trajectory(path, assembly.model, assembly.q_grasp)
    elbow = assembly.model.idx_qs[assembly.model.getJointId("elbow_joint")]
    np.testing.assert_array_equal(trajectory.Q[:, elbow], values)
    for row, bad, match in ((22_001, "nan", "NaN"), (10_002, "abc", "not a number")):
        broken = list(lines)
        broken[row - 1] = bad
        with pytest.raises(FileFormatError, match=match) as error:
            read_trajectory(write(tmp_path, "\n".join(broken) + "\n"), assembly.model, [0] * 22)
        assert error.value.row == row


def test_npy_of_integers_and_float32_read_as_floats(assemblies, tmp_path):
    assembly = assemblies[ROBOT]
    Q = np.tile(np.round(assembly.q_grasp), (2, 1))
    for dtype in (np.int16, np.float32):
        np.save(tmp_path / "q.npy", Q.astype(dtype))
        read = read_trajectory(tmp_path / "q.npy", assembly.model, assembly.q_grasp).Q
        np.testing.assert_array_equal(read, Q.astype(dtype).astype(float))
        assert read.dtype == float


def test_trajectory_files_are_checked_before_they_are_opened(assemblies, tmp_path):
    """A pipe with no writer would block ``open`` for ever: it is refused first, as are a
    device and a directory."""
    import os

    assembly = assemblies[ROBOT]
    os.mkfifo(tmp_path / "q.csv")
    (tmp_path / "d.npy").mkdir()
    for path in (tmp_path / "q.csv", "/dev/zero", tmp_path / "d.npy"):
        with pytest.raises(statics.PathError, match="not a regular file"):
            read_trajectory(path, assembly.model, assembly.q_grasp)


def test_result_csv_and_plots_replace_a_file_whole_and_leave_nothing_else(small_sweep, tmp_path):
    _, result = small_sweep
    for name, write_it in (
        ("r.csv", lambda p: write_result_csv(p, result)),
        ("t.png", lambda p: trajectory_plot(result, p)),
        ("w.png", lambda p: workspace_plot(result, p)),
    ):
        target = tmp_path / name
        target.write_bytes(b"old")
        assert write_it(target) == target
        data = target.read_bytes()
        assert data != b"old" and (name.endswith(".csv") or data[:8] == b"\x89PNG\r\n\x1a\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.csv", "t.png", "w.png"]
    assert len(read_result_csv(tmp_path / "r.csv")["index"]) == len(result)
    with pytest.raises(statics.PathError, match=r"NAME\.png"):
        trajectory_plot(result, tmp_path / "plot")  # matplotlib would have written plot.png
    with pytest.raises(statics.PathError, match="is a directory"):
        write_result_csv(tmp_path, result)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.csv", "t.png", "w.png"]


def test_sweep_command_replaces_its_outputs_and_refuses_bad_ones_before_the_work(tmp_path, capsys):
    q_file = write(tmp_path, "time,elbow_joint\n0,1.0\n0.5,1.2\n")
    out, plot = tmp_path / "r.csv", tmp_path / "r.png"
    out.write_text("old\n")
    common = ["sweep", "--q-file", str(q_file), "--no-progress"]
    assert main([*common, "--out", str(out), "--plot", str(plot)]) in (0, 1)
    assert len(read_result_csv(out)["index"]) == 2 and not_blank(plot)
    capsys.readouterr()
    for bad in (["--plot", str(tmp_path)], ["--out", str(q_file)], ["--plot", str(out)]):
        assert main([*common, "--out", str(out), *bad]) == 2
        err = capsys.readouterr()
        assert len(err.err.strip().splitlines()) == 1 and "configurations in" not in err.out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["q.csv", "r.csv", "r.png"]
