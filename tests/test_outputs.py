"""Outputs are written whole or not at all: the atomic writer of every command's files, a
write that fails (the file-size limit standing in for a full disk), and ``statics sweep
--out`` killed with SIGKILL at random moments, which leaves no file, the old one, or the
whole new one."""

from __future__ import annotations

import os
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import robots
from statics import StaticsError
from statics.exceptions import PathError
from statics.manipulator.trajectory import read_result_csv
from statics.validation import atomic_output, write_atomic

ROOT = Path(__file__).resolve().parents[1]
ENV = {"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin", "PYTHONDONTWRITEBYTECODE": "1"}
SWEEP = (sys.executable, "-m", "statics", "sweep", "--q-file")
EVALUATE = (sys.executable, "-m", "statics", "evaluate", "--random", "400", "--no-progress")
#: Rows of the trajectory the killed sweeps write (a few seconds of work and writing).
KILLED_ROWS = 20_000


def _entries(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def test_atomic_output_renames_a_complete_file_and_keeps_the_permissions(tmp_path):
    target = tmp_path / "out.csv"
    target.write_text("old\n")
    target.chmod(0o640)
    with atomic_output("out", target, "w") as stream:
        stream.write("a,b\n")
        assert target.read_text() == "old\n"  # untouched until the block ends
        assert len(_entries(tmp_path)) == 2  # the temporary file beside it
        stream.write("1,2\n")
    assert target.read_text() == "a,b\n1,2\n"
    assert target.stat().st_mode & 0o777 == 0o640
    assert _entries(tmp_path) == ["out.csv"]
    with atomic_output("out", tmp_path / "new.bin", "wb") as stream:
        stream.write(b"\x00\xff")
    assert (tmp_path / "new.bin").read_bytes() == b"\x00\xff"
    with atomic_output("out", os.devnull, "w") as stream:
        stream.write("discarded")
    assert Path(os.devnull).is_char_device()


def test_atomic_output_that_fails_leaves_the_old_file_and_no_temporary_one(tmp_path):
    target = tmp_path / "out.csv"
    target.write_text("old\n")
    with pytest.raises(ZeroDivisionError), atomic_output("out", target, "w") as stream:
        stream.write("half a file")
        raise ZeroDivisionError
    assert target.read_text() == "old\n" and _entries(tmp_path) == ["out.csv"]
    with pytest.raises(KeyboardInterrupt), atomic_output("out", tmp_path / "x.csv", "w"):
        raise KeyboardInterrupt
    assert _entries(tmp_path) == ["out.csv"]


@pytest.mark.parametrize(
    "path",
    ["folder", "missing/x.csv", "/dev/full", "/dev/zero", "fifo", "", None, 3],
)
def test_atomic_output_refuses_a_bad_path_before_opening_anything(tmp_path, path):
    (tmp_path / "folder").mkdir()
    os.mkfifo(tmp_path / "fifo")
    before = _entries(tmp_path)
    where = tmp_path / path if isinstance(path, str) and path and path[0] != "/" else path
    with pytest.raises(PathError):
        atomic_output("out", where, "w")
    assert _entries(tmp_path) == before
    with pytest.raises(StaticsError):
        atomic_output("out", tmp_path / "x.csv", "a")  # only "w" and "wb"
    with pytest.raises(PathError):
        write_atomic("out", where, "data")


def _file_size_limit(limit: int) -> None:
    """In the child: writes past ``limit`` bytes fail with EFBIG (a full disk's stand-in)."""
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))


def _trajectory(folder: Path, rows: int) -> Path:
    robot = robots.load("ur5_allegro")
    Q = np.tile(robot.q_grasp, (rows, 1))
    Q[:, 2] = np.linspace(0.5, 2.0, rows)  # the elbow moves; the grasp stays
    path = folder / "q.npy"
    np.save(path, Q)
    return path


@pytest.fixture(scope="module")
def q_file(tmp_path_factory) -> Path:
    return _trajectory(tmp_path_factory.mktemp("traj"), KILLED_ROWS)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("output", "extra"),
    [("out", "r.csv"), ("plot", "r.png")],
)
def test_a_write_that_fails_is_one_line_exit_2_and_no_half_file(tmp_path, q_file, output, extra):
    """The file-size limit makes the write fail part-way (EFBIG, as ENOSPC on a full disk):
    the old file stays, no temporary file is left, and the error is one line."""
    target = tmp_path / extra
    target.write_bytes(b"old")
    matplotlib = {"MPLCONFIGDIR": str(tmp_path / "mpl")}  # its font cache built beforehand
    subprocess.run([sys.executable, "-c", "import matplotlib.pyplot"], env=ENV | matplotlib)
    done = subprocess.run(
        [*SWEEP, str(q_file), f"--{output}", str(target), "--no-progress"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
        env=ENV | matplotlib,
        preexec_fn=lambda: _file_size_limit(20_000),
    )
    assert done.returncode == 2, done.stderr
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr, done.stderr
    assert f"--{output}" in done.stderr and "cannot write it" in done.stderr, done.stderr
    assert target.read_bytes() == b"old"
    assert [p for p in _entries(tmp_path) if p not in ("mpl", extra)] == []


def test_evaluate_json_that_fails_to_write_leaves_no_file(tmp_path):
    target = tmp_path / "q.json"
    done = subprocess.run(
        [*EVALUATE, "--json", str(target)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
        env=ENV,
        preexec_fn=lambda: _file_size_limit(5_000),
    )
    assert done.returncode == 2 and "--json" in done.stderr, done.stderr
    assert done.stderr.count("\n") == 1 and _entries(tmp_path) == []


def _complete(path: Path) -> bool:
    """Whether ``path`` is the whole result CSV of the killed sweeps: every row, in order."""
    columns = read_result_csv(path)
    return np.array_equal(columns["index"], np.arange(KILLED_ROWS)) and path.read_bytes()[-1:] == (
        b"\n"
    )


def _kill_during_sweep(q_file: Path, target: Path, rng: np.random.Generator, wait: str) -> None:
    """Start ``statics sweep --out target`` and SIGKILL it: after a random delay, a random
    delay after its temporary file appears (inside the write), or once it has ended."""
    process = subprocess.Popen(
        [*SWEEP, str(q_file), "--out", str(target), "--no-progress"],
        cwd=target.parent,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=ENV,
    )
    try:
        if wait == "any time":
            time.sleep(rng.uniform(0.5, 8.0))
        elif wait == "after the end":
            process.wait(timeout=300)
        else:
            deadline = time.monotonic() + 120.0
            while time.monotonic() < deadline and process.poll() is None:
                if any(p.startswith(f".{target.name}.") for p in _entries(target.parent)):
                    break
                time.sleep(0.005)
            time.sleep(rng.uniform(0.0, 0.4))  # the write takes longer
    finally:
        process.send_signal(signal.SIGKILL)
        process.wait(timeout=60)


@pytest.mark.slow
def test_a_sweep_killed_at_random_moments_leaves_no_half_written_csv(tmp_path, q_file):
    """Seeded kills, half at any moment, half inside the write, and a last run left to
    end: the CSV is absent or whole, and a file that was there before is either intact or
    replaced whole."""
    rng = np.random.default_rng(20250611)
    old = b"index,margin\n0,0.5\n"
    outcomes = []
    waits = ["any time"] * 4 + ["in the write"] * 4 + ["after the end"]
    for trial, wait in enumerate(waits):
        folder = tmp_path / f"trial{trial}"
        folder.mkdir()
        target = folder / "X.csv"
        existing = trial % 2 == 1 or wait == "after the end"
        if existing:
            target.write_bytes(old)
        _kill_during_sweep(q_file, target, rng, wait)
        if not target.exists():
            assert not existing, "the old file was removed"
            outcomes.append("none")
        elif existing and target.read_bytes() == old:
            outcomes.append("old")
        else:
            assert _complete(target), f"trial {trial}: a half-written file"
            outcomes.append("new")
        assert [p for p in _entries(folder) if not p.startswith(".")] in ([], ["X.csv"])
    print("outcomes of the kills:", outcomes)
    assert set(outcomes[4:8]) & {"none", "old"}, outcomes  # killed inside the write
    assert outcomes[-1] == "new", outcomes  # the old file replaced whole
