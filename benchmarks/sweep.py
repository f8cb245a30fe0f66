"""7. sweep: budgets over many configurations, against the torque_budget loop and the bare calls.

On ur5_allegro (0.3 kg sphere, soft fingers, 8-edge cones, capacity included),
arm poses drawn around the grasp (hand at its grasp), measured in one run:

- ``torque_budget`` in a Python loop (what a user writes today);
- ``statics.sweep`` serial;
- the floor: every solver call that sweep makes, recorded while it runs and
  replayed bare: PIQP's (setups, ``update``, solves) and the LAPACK solves of
  the certificates (``numpy.linalg.solve`` and LAPACK's ``dgesv``: the
  certified vertices of the capacity LPs and the active sets of the min-norm
  forces), plus the Pinocchio
  kinematics of each q (``computeJointJacobians``, ``updateFramePlacements``,
  four ``getFrameJacobian``, ``computeGeneralizedGravity``);
- the bare calls of a sweep that would solve every problem with PIQP: the
  kinematics of each q, the min-norm QP re-solved after ``update`` and each
  capacity LP set up and solved (the floor of solving without certificates);
- a dense PIQP capacity LP re-solved after ``update`` of its matrices against a
  new setup (why the LPs are set up per q);
- a ``LocalCluster`` of 2 single-thread workers against serial on the same
  configurations (the serial runs first, before the cluster and its client
  threads start; each the best of 3 runs), and the round trip of an empty chunk
  task (scheduling overhead);
- peak memory of a sweep of many configurations in a fresh process: its
  ``VmHWM`` (``/proc/self/status``), the high-water mark of its own address
  space (``ru_maxrss`` would also count the benchmark process it was forked
  from, whose resident size Linux carries over ``exec``).
"""

from __future__ import annotations

import contextlib
import functools
import json
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pinocchio as pin
import piqp
import scipy.linalg.lapack

import robots
import statics
from benchmarks.report import Report, Target, table
from statics import distributed
from statics.manipulator.budget import capacity as capacity_module
from statics.solvers import PiqpProblem, vertex
from statics.solvers.piqp_ import piqp_matrix, piqp_solver

ROBOT = "ur5_allegro"


def configurations(assembly: Any, n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    Q = np.tile(assembly.q_grasp, (n, 1))
    Q[:, :6] += 0.3 * rng.normal(size=(n, 6))
    model = assembly.model  # within the joint limits, as sweep requires
    return np.clip(Q, model.lowerPositionLimit, model.upperPositionLimit)


def rate(fn: Any, n: int, repeats: int) -> float:
    """Best configurations per second over ``repeats`` runs."""
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return n / best


#: The LAPACK solves of the certificates: numpy's (stacked systems) and ``dgesv`` itself
#: (:mod:`statics.solvers.dense`), by name: where each is looked up, and the function.
LAPACK_SOLVES = {"numpy solve": (np.linalg, "solve"), "dgesv": (scipy.linalg.lapack, "dgesv")}
LAPACK_FUNCTIONS = {name: getattr(owner, a) for name, (owner, a) in LAPACK_SOLVES.items()}


@contextlib.contextmanager
def lapack_wrapped(wrap: Callable[[str, Any], Any]) -> Iterator[None]:
    """While inside, each function of :data:`LAPACK_SOLVES` is ``wrap(name, function)``."""
    try:
        for name, (owner, attribute) in LAPACK_SOLVES.items():
            setattr(owner, attribute, wrap(name, LAPACK_FUNCTIONS[name]))
        yield
    finally:
        for name, (owner, attribute) in LAPACK_SOLVES.items():
            setattr(owner, attribute, LAPACK_FUNCTIONS[name])


def recorded_calls(assembly: Any, Q: np.ndarray) -> list[tuple[str, tuple, dict]]:
    """The solver calls of one sweep, in order: (name, args, kwargs), PIQP's ("setup",
    "update", "solve") and the LAPACK solves' (the names of :data:`LAPACK_SOLVES`)."""
    calls: list[tuple[str, tuple, dict]] = []
    originals = {name: getattr(piqp.DenseSolver, name) for name in ("setup", "update", "solve")}

    def recorder(name: str, fn: Any, method: bool) -> Any:
        def call(*args: Any, **kwargs: Any) -> Any:
            own = args[int(method) :]  # a method's arguments after self
            copied = tuple(a.copy() if isinstance(a, np.ndarray) else a for a in own)
            calls.append((name, copied, dict(kwargs)))
            return fn(*args, **kwargs)

        return call

    try:
        for name, fn in originals.items():
            setattr(piqp.DenseSolver, name, recorder(name, fn, True))
        with lapack_wrapped(lambda name, fn: recorder(name, fn, False)):
            statics.sweep(assembly, Q, chunk_size=len(Q))
    finally:
        for name, fn in originals.items():
            setattr(piqp.DenseSolver, name, fn)
    return calls


def certificate_checks(assembly: Any, Q: np.ndarray) -> tuple[float, float]:
    """One sweep's time in its vertex certificates (``statics.solvers.vertex._certify``)
    and, of that, in their LAPACK solves [s]: the rest is their numpy checks."""
    spent = {"certify": 0.0, "lapack": 0.0}
    inside = [False]
    certify = vertex._certify

    def timed_certify(
        lps: vertex.LpBatch, s: Any, index: np.ndarray, scale: tuple[np.ndarray, np.ndarray]
    ) -> tuple[np.ndarray, np.ndarray]:
        start, inside[0] = time.perf_counter(), True
        try:
            return certify(lps, s, index, scale)
        finally:
            inside[0] = False
            spent["certify"] += time.perf_counter() - start

    def timed_lapack(_: str, fn: Any) -> Any:
        def call(*args: Any, **kwargs: Any) -> Any:
            start = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                if inside[0]:
                    spent["lapack"] += time.perf_counter() - start

        return call

    try:
        vertex._certify = timed_certify
        with lapack_wrapped(timed_lapack):
            statics.sweep(assembly, Q, chunk_size=len(Q))
    finally:
        vertex._certify = certify
    return spent["certify"], spent["lapack"]


def bare_replay(assembly: Any, Q: np.ndarray, calls: list[tuple[str, tuple, dict]]) -> None:
    """The solver calls replayed (PIQP on solvers with the same settings), and the
    kinematics per q."""
    model, data = assembly.model, assembly.model.createData()
    frames = [tip.frame_id for tip in assembly.fingertips]
    for q in Q:
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        for fid in frames:
            pin.getFrameJacobian(model, data, fid, pin.LOCAL)
        pin.computeGeneralizedGravity(model, data, q)
    solver = piqp_solver()
    for name, args, kwargs in calls:
        if name in LAPACK_FUNCTIONS:
            try:
                LAPACK_FUNCTIONS[name](*args, **kwargs)
            except np.linalg.LinAlgError:
                pass
        elif name == "setup":
            solver = piqp_solver()  # the library's settings
            solver.setup(*args, **kwargs)
        elif name == "update":
            solver.update(*args, **kwargs)
        else:
            solver.solve()


def piqp_every_problem(assembly: Any, Q: np.ndarray) -> Callable[[], None]:
    """The bare calls of solving every configuration's problems with PIQP (the min-norm
    QP of the grasp re-solved after ``update(b)``, each capacity LP set up and solved),
    with the kinematics of each q: a function that makes them."""
    lps: list[Any] = []
    wrenches: list[tuple[Any, np.ndarray]] = []
    build, many = capacity_module.capacity_lps, statics.ContactForceSolver.solve_many

    def record_lps(*args: Any, **kwargs: Any) -> Any:
        lps.append(build(*args, **kwargs))
        return lps[-1]

    def record_wrenches(self: Any, W: Any, polish: bool = False) -> Any:
        wrenches.append((self, np.array(W)))
        return many(self, W, polish)

    capacity_module.capacity_lps = record_lps
    statics.ContactForceSolver.solve_many = record_wrenches  # type: ignore[assignment]
    try:
        statics.sweep(assembly, Q, chunk_size=len(Q))
    finally:
        capacity_module.capacity_lps = build
        statics.ContactForceSolver.solve_many = many  # type: ignore[method-assign]
    qp_calls = [(solver._problem._piqp, solver._b_of_w * w) for solver, W in wrenches for w in W]
    lp_data = [(lp.c, lp.A[i], lp.b[i], lp.C[i], lp.d[i]) for lp in lps for i in range(len(lp))]

    def replay() -> None:
        bare_replay(assembly, Q, [])
        for qp, b in qp_calls:
            qp.update(b=b)
            qp.solve()
        for c, A, b, C, d in lp_data:
            n = len(c)
            solver = piqp_solver()
            free = np.full(n, np.inf)
            solver.setup(np.zeros((n, n)), c, A, b, C, None, d, -free, free)
            solver.solve()

    return replay


def lp_update_against_setup(assembly: Any, Q: np.ndarray) -> tuple[float, float]:
    """Median [s] of capacity-LP setup+solve and of update(A, G, b, h)+solve, same LPs."""
    captured: list[tuple] = []
    original = PiqpProblem.__init__

    def capture(self: Any, *args: Any, **kwargs: Any) -> None:
        if kwargs.get("name") == "capacity":
            captured.append(args)
        original(self, *args, **kwargs)

    PiqpProblem.__init__ = capture  # type: ignore[method-assign]
    try:
        statics.sweep(assembly, Q, chunk_size=len(Q))
    finally:
        PiqpProblem.__init__ = original  # type: ignore[method-assign]

    def setups() -> None:
        for P, c, A, b, G, h, xl, xu in captured:
            s = piqp_solver()
            s.setup(
                piqp_matrix(P, False),
                c,
                piqp_matrix(A, False),
                b,
                piqp_matrix(G, False),
                None,
                h,
                xl,
                xu,
            )
            s.solve()

    if not captured:
        return float("nan"), float("nan")
    P, c, A, b, G, h, xl, xu = captured[0]
    kept = piqp_solver()
    kept.setup(
        piqp_matrix(P, False), c, piqp_matrix(A, False), b, piqp_matrix(G, False), None, h, xl, xu
    )

    def updates() -> None:
        for _, _, A, b, G, h, _, _ in captured:
            kept.update(A=piqp_matrix(A, False), b=b, G=piqp_matrix(G, False), h_u=h)
            kept.solve()

    n = len(captured)
    return 1.0 / rate(setups, n, 3), 1.0 / rate(updates, n, 3)


def _noop(_: Any, i: int) -> int:
    return i


def cluster_speedup(assembly: Any, Q: np.ndarray, chunk: int, repeats: int) -> dict[str, float]:
    """Serial and cluster rates, each the best of ``repeats`` runs, and the round trip of
    an empty task."""
    serial = rate(lambda: statics.sweep(assembly, Q, chunk_size=chunk), len(Q), repeats)
    client = distributed.local_client(2)
    try:
        recipe = functools.partial(robots.load, ROBOT)
        client.run(distributed.built, recipe)  # every worker builds the robot before timing
        statics.sweep(assembly, Q[:chunk], client=client, recipe=recipe, chunk_size=chunk)
        parallel = rate(
            lambda: statics.sweep(assembly, Q, chunk_size=chunk, client=client, recipe=recipe),
            len(Q),
            repeats,
        )
        tasks = 200
        start = time.perf_counter()
        list(distributed.map_chunks(_noop, ((i,) for i in range(tasks)), client=client))
        overhead = (time.perf_counter() - start) / tasks
    finally:
        cluster = client.cluster
        client.close()
        cluster.close()
    return {"serial": serial, "cluster": parallel, "overhead_s": overhead}


MEMORY_SCRIPT = """
import sys, numpy as np, robots, statics
n = int(sys.argv[1])
a = robots.load("ur5_allegro")
Q = np.lib.format.open_memmap(sys.argv[2], mode="w+", dtype=float, shape=(n, a.model.nq))
rng = np.random.default_rng(0)
for s in range(0, n, 100000):
    m = min(n, s + 100000) - s
    Q[s:s + m] = a.q_grasp
    Q[s:s + m, :6] += 0.3 * rng.normal(size=(m, 6))
    Q[s:s + m] = np.clip(Q[s:s + m], a.model.lowerPositionLimit, a.model.upperPositionLimit)
r = statics.sweep(a, Q, chunk_size=4096)
status = open("/proc/self/status").read().split("VmHWM:")[1].split()
print(int(status[0]) * 1024, len(r))  # kB
"""


def peak_memory(n: int, path: str) -> float:
    """Peak resident memory [bytes] of a fresh process sweeping n memory-mapped configurations."""
    out = subprocess.run(
        [sys.executable, "-c", MEMORY_SCRIPT, str(n), path],
        check=True,
        capture_output=True,
        text=True,
        env=os.environ | {"PYTHONPATH": os.getcwd()},
    ).stdout.split()
    os.remove(path)
    return float(out[0])


def run(quick: bool) -> Report:
    assembly = robots.load(ROBOT)
    n = 200 if quick else 5000
    Q = configurations(assembly, n)
    held = assembly.place_object(Q[0])
    loop = rate(lambda: [statics.torque_budget(assembly, q, held) for q in Q], n, 1 if quick else 3)
    serial = rate(lambda: statics.sweep(assembly, Q, chunk_size=n), n, 1 if quick else 3)
    calls = recorded_calls(assembly, Q)
    setups = sum(name == "setup" for name, _, _ in calls)
    floor = rate(lambda: bare_replay(assembly, Q, calls), n, 1 if quick else 3)
    piqp_floor = rate(piqp_every_problem(assembly, Q), n, 1 if quick else 3)
    certify_s, certify_lapack_s = certificate_checks(assembly, Q)
    checks_us = (certify_s - certify_lapack_s) / n * 1e6
    checks_lapack_us = certify_lapack_s / n * 1e6
    lp_setup, lp_update = lp_update_against_setup(assembly, Q[: min(n, 500)])
    cluster = cluster_speedup(
        assembly,
        configurations(assembly, 1000 if quick else 100_000),
        250 if quick else 2000,
        1 if quick else 3,
    )
    n_memory = 2_000 if quick else 1_000_000
    with tempfile.TemporaryDirectory() as folder:
        memory = peak_memory(n_memory, os.path.join(folder, "q.npy"))
    load = os.getloadavg()[0]
    rows = [
        ["torque_budget loop", f"{loop:.0f}", "1.00x"],
        ["sweep (serial)", f"{serial:.0f}", f"{serial / loop:.2f}x"],
        ["its PIQP, LAPACK and Pinocchio calls, bare", f"{floor:.0f}", f"{floor / loop:.2f}x"],
        [
            "PIQP for every problem + Pinocchio, bare",
            f"{piqp_floor:.0f}",
            f"{piqp_floor / loop:.2f}x",
        ],
        ["sweep, LocalCluster of 2", f"{cluster['cluster']:.0f}", ""],
        ["sweep, serial (same configurations)", f"{cluster['serial']:.0f}", ""],
    ]
    text = (
        f"{n} configurations of {ROBOT}, capacity included; load average {load:.2f} at the end "
        f"(`os.getloadavg`).\n\n"
        + table(["method", "configurations/s", "vs loop"], rows)
        + f"\n\nPIQP problems set up by the serial sweep: {setups} for {n} configurations "
        "(the other capacity LPs and min-norm forces are certified by kept active sets).\n\n"
        f"The vertex certificates' numpy checks take {checks_us:.1f} us per configuration, "
        f"their LAPACK solves {checks_lapack_us:.1f} us (both grow with the kept sets tried).\n\n"
        f"Capacity LP (dense PIQP): new setup + solve {lp_setup * 1e6:.0f} us, "
        f"update of its matrices + solve {lp_update * 1e6:.0f} us.\n\n"
        f"Scheduling overhead per chunk (empty task round trip): "
        f"{cluster['overhead_s'] * 1e3:.2f} ms.\n\n"
        f"Peak memory of a sweep of {n_memory} memory-mapped configurations: "
        f"{memory / 2**20:.0f} MiB.\n"
    )
    data = {
        "loop": loop,
        "sweep": serial,
        "floor": floor,
        "piqp_setups": setups,
        "piqp_every_problem": piqp_floor,
        "certificate_checks_us": checks_us,
        "certificate_lapack_us": checks_lapack_us,
        "lp_setup_s": lp_setup,
        "lp_update_s": lp_update,
        "cluster": cluster,
        "peak_memory_bytes": memory,
        "n_memory": n_memory,
        "load": load,
    }
    targets = [
        Target(
            ">= 5000 configurations/s, one core", ">= 5000/s", f"{serial:.0f}/s", serial >= 5000
        ),
        Target.at_least(
            "LocalCluster of 2 vs serial",
            cluster["cluster"] / cluster["serial"],
            1.6,
            "measure on an idle machine",
        ),
        Target(
            f"peak memory, {n_memory} configurations",
            "< 1 GiB",
            f"{memory / 2**30:.2f} GiB",
            memory < 2**30,
        ),
    ]
    json.dumps(data)  # JSON-ready
    return Report("sweep", "sweep: budgets over many configurations", text, data, targets)
