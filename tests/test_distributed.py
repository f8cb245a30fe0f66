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
