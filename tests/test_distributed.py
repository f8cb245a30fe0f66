"""Sweeps and grasp evaluations on a real Dask LocalCluster give the serial arrays exactly."""

import dataclasses
import functools
import json
import os

import numpy as np
import pytest

import robots
import statics
from statics import distributed
from statics.analysis.quality import random_sphere_grasps

distributed_module = pytest.importorskip("distributed")

ROBOT = "ur5_allegro"


@pytest.fixture(scope="module")
def client():
    c = distributed.local_client(2)
    yield c
    cluster = c.cluster
    c.close()
    cluster.close()


def _trim_threshold() -> str | None:
    return os.environ.get("MALLOC_TRIM_THRESHOLD_")


def _arena_max() -> str | None:
    return os.environ.get("MALLOC_ARENA_MAX")


def test_local_workers_keep_glibcs_malloc_thresholds(monkeypatch, capsys):
    """Dask's default nannies set MALLOC_TRIM_THRESHOLD_ (a sweep chunk then runs
    1.3-1.6x slower); the workers of local_client keep glibc's dynamic thresholds and
    allocate from one arena, and the command line warns of a scheduler whose workers
    do not keep the thresholds."""
    from statics.cli.main import main

    monkeypatch.delenv("MALLOC_TRIM_THRESHOLD_", raising=False)
    ours = distributed.local_client(1)
    try:
        assert set(ours.run(_trim_threshold).values()) == {None}
        assert set(ours.run(_arena_max).values()) == {"1"}
        assert distributed.trimming_workers(ours) == []
        command = ["evaluate", "--random", "20", "--no-progress"]
        assert main([*command, "--scheduler", ours.cluster.scheduler_address]) == 0
        assert "MALLOC_TRIM_THRESHOLD_" not in capsys.readouterr().err
    finally:
        cluster = ours.cluster
        ours.close()
        cluster.close()
    default = distributed_module.LocalCluster(n_workers=1, processes=True, dashboard_address=None)
    with distributed_module.Client(default) as c:
        assert set(c.run(_trim_threshold).values()) == {"65536"}
        assert distributed.trimming_workers(c) == list(c.nthreads())
        assert main([*command, "--scheduler", default.scheduler_address]) == 0
        assert "1 of 1 workers run with MALLOC_TRIM_THRESHOLD_ set" in capsys.readouterr().err
    default.close()


def test_sweep_on_a_cluster_equals_the_serial_sweep(assemblies, client, rng):
    assembly = assemblies[ROBOT]
    Q = np.tile(assembly.q_grasp, (40, 1))
    Q[:, :6] += 0.3 * rng.normal(size=(40, 6))
    options = {"object_mass": 0.5, "objective": "torque_aware"}
    serial = statics.sweep(assembly, Q, chunk_size=6, **options)
    recipe = functools.partial(robots.load, ROBOT)
    remote = statics.sweep(assembly, Q, chunk_size=6, client=client, recipe=recipe, **options)
    for field in dataclasses.fields(statics.Sweep):
        a, b = getattr(serial, field.name), getattr(remote, field.name)
        if isinstance(a, np.ndarray):
            np.testing.assert_array_equal(a, b, err_msg=field.name)
    # Each worker built the robot once, though it ran several chunks.
    builds = client.run(distributed.worker_builds)
    assert sorted(builds.values()) == [1, 1]
    # The comparison can tell sweeps apart: a heavier object gives other arrays.
    heavier = statics.sweep(assembly, Q, chunk_size=6, **(options | {"object_mass": 0.51}))
    assert not np.array_equal(serial.utilisation, heavier.utilisation)


def test_grasp_evaluation_on_a_cluster_equals_one_call(client):
    points, normals = random_sphere_grasps(300, 4, seed=3)
    whole = statics.evaluate_grasps(points, normals, 0.5, "soft", 0.002)
    chunked = statics.evaluate_grasps_chunked(points, normals, 0.5, "soft", 0.002, chunk_size=64)
    remote = statics.evaluate_grasps_chunked(
        points, normals, 0.5, "soft", 0.002, chunk_size=64, client=client
    )
    for result in (chunked, remote):
        for name in ("force_closure", "epsilon", "sigma_min", "isotropy", "length"):
            np.testing.assert_array_equal(getattr(result, name), getattr(whole, name), name)
        assert result.epsilon_status == whole.epsilon_status
    assert 0 < whole.force_closure.sum() < 300  # both verdicts occur


def test_chunks_come_back_in_order_with_a_bounded_queue(client):
    """``slice(None, i)`` as the task: its first argument is the (absent) recipe's object."""
    chunks = distributed.map_chunks(
        slice, ((i,) for i in range(12)), client=client, max_in_flight=3
    )
    assert list(chunks) == [slice(None, i) for i in range(12)]


def test_evaluate_command_on_local_workers_equals_the_serial_command(tmp_path, capsys):
    from statics.cli.main import main

    serial, remote = tmp_path / "serial.json", tmp_path / "remote.json"
    common = ["evaluate", "--random", "150", "--seed", "4", "--no-progress"]
    assert main([*common, "--json", str(serial)]) == 0
    assert main([*common, "--workers", "2", "--chunk-size", "40", "--json", str(remote)]) == 0
    a, b = (json.loads(p.read_text()) for p in (serial, remote))
    assert a == b
    assert 0 < sum(a["force_closure"]) < 150  # both verdicts occur
    assert main([*common, "--workers", "0"]) == 2
    assert "workers" in capsys.readouterr().err


# --- recipes, clients and schedulers that are not what they should be ---------------------

import socket  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import textwrap  # noqa: E402
import threading  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from statics.cli.main import main  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def _not_a_robot() -> dict[str, int]:
    return {"model": 3}


def _another_robot() -> robots.Assembly:
    return robots.load("panda")


def test_recipes_that_build_no_robot_or_another_are_typed_errors_from_the_workers(
    assemblies, client
):
    """What a recipe builds is checked where it is built, and the typed error comes back;
    a lambda (pickled by value by Dask's cloudpickle) is a valid recipe."""
    assembly = assemblies["allegro"]
    Q = np.tile(assembly.q_grasp, (4, 1))
    serial = statics.sweep(assembly, Q, chunk_size=2)
    remote = statics.sweep(
        assembly, Q, chunk_size=2, client=client, recipe=lambda: robots.load("allegro")
    )
    np.testing.assert_array_equal(remote.utilisation, serial.utilisation)
    cases = {
        _not_a_robot: "a robot with a pinocchio model",
        _another_robot: "this is another one",
        functools.partial(robots.load, "nope"): "unknown robot .*'nope'",
    }
    for recipe, message in cases.items():
        with pytest.raises(statics.StaticsError, match=message) as error:
            statics.sweep(assembly, Q, chunk_size=2, client=client, recipe=recipe)
        assert "\n" not in str(error.value)
    with pytest.raises(statics.InvalidValueError, match="cannot be pickled"):
        statics.sweep(
            assembly, Q, client=client, recipe=functools.partial(robots.load, threading.Lock())
        )


@pytest.mark.slow
def test_a_recipe_defined_in_the_users_script_works_on_a_cluster(tmp_path):
    """A module-level function of the user's own script (``__main__``, which Dask pickles by
    value) builds the robot on a one-worker LocalCluster; the arrays are the serial ones."""
    script = tmp_path / "my_sweep.py"
    script.write_text(
        textwrap.dedent(
            """
            import numpy as np
            import robots
            import statics
            from distributed import Client, LocalCluster


            def build():
                return robots.load("allegro")


            if __name__ == "__main__":
                robot = build()
                Q = np.tile(robot.q_grasp, (6, 1))
                Q[:, 1] += np.linspace(0.0, 0.1, 6)
                cluster = LocalCluster(
                    n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None
                )
                with cluster, Client(cluster) as client:
                    remote = statics.sweep(robot, Q, chunk_size=2, client=client, recipe=build)
                    builds = sum(client.run(statics.distributed.worker_builds).values())
                serial = statics.sweep(robot, Q, chunk_size=2)
                same = all(
                    np.array_equal(getattr(remote, name), getattr(serial, name))
                    for name in ("status", "utilisation", "capacity", "friction_utilisation")
                )
                print("same", same, "builds", builds)
            """
        )
    )
    done = subprocess.run(
        [sys.executable, str(script)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
        env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"},
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert "same True builds 1" in done.stdout, done.stdout + done.stderr[-3000:]


@pytest.fixture
def silent_port():
    """A loopback port that accepts connections and never answers (closed after)."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(8)
    accepted: list[socket.socket] = []
    stop = threading.Event()

    def serve() -> None:
        server.settimeout(0.1)
        while not stop.is_set():
            try:
                accepted.append(server.accept()[0])
            except OSError:
                continue

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    yield server.getsockname()[1]
    stop.set()
    thread.join(5)
    for connection in accepted:
        connection.close()
    server.close()


@pytest.mark.slow
def test_a_scheduler_that_accepts_and_never_answers_times_out(silent_port, capsys):
    address = f"tcp://127.0.0.1:{silent_port}"
    started = time.monotonic()
    with pytest.raises(statics.InvalidValueError, match="gave no Dask handshake within 1 s"):
        distributed.connect(address, timeout=1.0)
    assert time.monotonic() - started < 10.0
    for command in ("evaluate", "sweep"):
        argv = [command, "--no-progress", "--scheduler", address, "--timeout", "1"]
        status = main([*argv, *(["--samples", "2"] if command == "sweep" else [])])
        err = capsys.readouterr().err.strip().splitlines()
        assert status == 2 and len(err) == 1 and "within 1 s" in err[0], err


def test_both_commands_wait_10_s_for_a_scheduler_by_default():
    from statics.cli.parser import build_parsers

    _, parsers = build_parsers()
    for command in ("evaluate", "sweep"):
        extra = ["--samples", "2"] if command == "sweep" else []
        args = parsers[command].parse_args(["--scheduler", "tcp://h:1", *extra])
        assert args.timeout == distributed.DEFAULT_SCHEDULER_TIMEOUT == 10.0


def test_a_scheduler_without_workers_and_a_closed_client_are_refused(assemblies):
    assembly = assemblies["allegro"]
    recipe = functools.partial(robots.load, "allegro")
    empty = distributed_module.LocalCluster(n_workers=0, processes=True, dashboard_address=None)
    try:
        with pytest.raises(statics.InvalidValueError, match="none joined within 1 s"):
            distributed.connect(empty.scheduler_address, timeout=1.0)
        client = distributed_module.Client(empty)
        with pytest.raises(statics.InvalidValueError, match=r"none joined within 0\.5 s"):
            distributed.check_client(client, timeout=0.5)
        client.close()
        with pytest.raises(statics.InvalidValueError, match="closed"):
            statics.sweep(assembly, assembly.q_grasp[None], client=client, recipe=recipe)
    finally:
        empty.close()
