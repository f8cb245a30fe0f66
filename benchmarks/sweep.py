"""7. sweep: budgets over many configurations, side by side with the scripts a user would write.

On ur5_allegro (0.3 kg sphere, soft fingers, 8-edge cones, capacity included), arm
poses drawn around the grasp (hand at its grasp), the object fixed in the hand as
``statics.sweep`` holds it, measured in one run:

- ``torque_budget`` in a Python loop, and ``statics.sweep`` serial (configurations
  per second, each the best of 3 runs);
- the peers (:mod:`benchmarks.peers`) on the first configurations: the Drake script
  whose programs are built once and updated per configuration, and the Pinocchio +
  cvxpy script with ``Parameter``s, each carrying the object at its pose in the
  hand's link (``wrist_3_link``) at the first configuration. Their answers (forces,
  torques, capacity) are checked first against ``torque_budget`` at the sweep's own
  object pose and against the sweep's capacities (1e-5, relative). Then, in
  interleaved rounds, the sweep of all of them (time per configuration) and each
  peer on its share of the round's configurations, one call each; per-configuration
  times are the median over the rounds of each round's total over its
  configurations;
- the floor (information, not a target): every PIQP, LAPACK and Pinocchio call the
  sweep makes, recorded while it runs and replayed bare
  (:mod:`benchmarks.recording`); and the bare calls of a sweep that would solve every
  problem with PIQP: the kinematics of each q, the min-norm QP (set up once from the
  grasp's public data) re-solved after ``update``, and each capacity LP set up and
  solved (what solving without certificates costs);
- a dense PIQP capacity LP re-solved after ``update`` of its matrices against a new
  setup (why the LPs are set up per q);
- a ``LocalCluster`` of 2 single-thread workers against serial on the same
  configurations (the serial runs first, before the cluster and its client threads
  start; each the best of 3 runs), and the round trip of an empty chunk task
  (scheduling overhead);
- peak memory of a sweep of many configurations in a fresh process: its ``VmHWM``
  (``/proc/self/status``), the high-water mark of its own address space (``ru_maxrss``
  would also count the benchmark process it was forked from, whose resident size
  Linux carries over ``exec``).
"""

from __future__ import annotations

import functools
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
import pinocchio as pin

import robots
import robots.spec
import statics
from benchmarks.patching import patched
from benchmarks.peers import cvxpy_script, drake_script
from benchmarks.peers.script import TOLERANCE, Answer, Design, Job, answer_error, capacity_value
from benchmarks.recording import (
    LAPACK_CALLS,
    PINOCCHIO_CALLS,
    PIQP_CALLS,
    Call,
    recording,
    replay,
)
from benchmarks.report import Rendered, Target, doc_body, format_time, table
from benchmarks.timing import Method, check
from statics import distributed
from statics.manipulator.budget import capacity as capacity_module
from statics.solvers import PiqpProblem, QuadraticProgram, piqp_matrix, piqp_solver

TITLE = "7. sweep: budgets over many configurations"
ROBOT = "ur5_allegro"
#: A built-in whose grasp is hyperstatic (its pads' torsion pair), and the most the
#: exclusion of its passive internal forces may cost the sweep.
HYPERSTATIC_ROBOT, HYPERSTATIC_COST = "panda", 1.10
#: The joint whose child link the peers carry the object in (the UR5's last link,
#: which the Allegro hand is welded to).
HAND_JOINT = "wrist_3_joint"
#: The target: the sweep's time per configuration over Drake's updated programs'.
DRAKE_GOAL = 0.2
DRAKE_UPDATED = drake_script.DrakeUpdated.name


def configurations(assembly: Any, n: int, seed: int = 0) -> np.ndarray:
    """n arm poses around the grasp (0.3 rad standard deviation), within the joint limits."""
    rng = np.random.default_rng(seed)
    Q = np.tile(assembly.q_grasp, (n, 1))
    Q[:, :6] += 0.3 * rng.normal(size=(n, 6))
    model = assembly.model  # within the joint limits, as sweep requires
    return np.clip(Q, model.lowerPositionLimit, model.upperPositionLimit)


def rate(fn: Callable[[], Any], n: int, repeats: int) -> float:
    """Best configurations per second over ``repeats`` runs."""
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return n / best


def recorded_calls(assembly: Any, Q: np.ndarray) -> list[Call]:
    """The PIQP, LAPACK and Pinocchio calls of one sweep, in order."""
    with recording(PIQP_CALLS + LAPACK_CALLS + PINOCCHIO_CALLS) as calls:
        statics.sweep(assembly, Q, chunk_size=len(Q))
    return calls


def bare_kinematics(assembly: Any, Q: np.ndarray) -> None:
    """The kinematics of each q: Jacobians, frame placements, four frame Jacobians, g(q)."""
    model, data = assembly.model, assembly.model.createData()
    frames = [tip.frame_id for tip in assembly.fingertips]
    for q in Q:
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        for fid in frames:
            pin.getFrameJacobian(model, data, fid, pin.LOCAL)
        pin.computeGeneralizedGravity(model, data, q)


def bare_force_qp(solver: statics.ContactForceSolver) -> Any:
    """A dense PIQP min-norm QP of the solver's grasp, set up from its public data."""
    grasp = solver.grasp
    G, H, m = grasp.grasp_map(), grasp.face_matrix(solver.edges, solver.approximation), grasp.dim
    lower, upper = np.full(m, -np.inf), np.full(m, np.inf)
    for s, c, (low, high) in zip(grasp.slices, grasp.contacts, solver.normal_bounds):
        lower[s.start + c.model.normal_index], upper[s.start + c.model.normal_index] = low, high
    qp = piqp_solver()  # the library's settings
    qp.setup(
        piqp_matrix(np.eye(m), False), np.zeros(m), piqp_matrix(G, False), np.zeros(6),
        piqp_matrix(H, False), None, np.zeros(len(H)), lower, upper,
    )  # fmt: skip
    return qp


def piqp_every_problem(assembly: Any, Q: np.ndarray) -> Callable[[], None]:
    """The bare calls of solving every configuration's problems with PIQP (module
    docstring): a function that makes them. The sweep's problems are read through
    public seams: ``ContactForceSolver.solve_many`` (its wrenches) and
    ``capacity.capacity_lps`` (its LP batches)."""
    lps: list[Any] = []
    wrenches: list[tuple[Any, np.ndarray]] = []

    def record_lps(build: Callable[..., Any]) -> Callable[..., Any]:
        def record(*args: Any, **kwargs: Any) -> Any:
            lps.append(build(*args, **kwargs))
            return lps[-1]

        return record

    def record_wrenches(many: Callable[..., Any]) -> Callable[..., Any]:
        def record(self: Any, W: Any, polish: bool = False) -> Any:
            wrenches.append((self, np.array(W)))
            return many(self, W, polish)

        return record

    with (
        patched(capacity_module, "capacity_lps", record_lps),
        patched(statics.ContactForceSolver, "solve_many", record_wrenches),
    ):
        statics.sweep(assembly, Q, chunk_size=len(Q))
    qp_calls = [(bare_force_qp(solver), W) for solver, W in wrenches]
    lp_data = [(lp.c, lp.A[i], lp.b[i], lp.C[i], lp.d[i]) for lp in lps for i in range(len(lp))]

    def replayed() -> None:
        bare_kinematics(assembly, Q)
        for qp, W in qp_calls:
            for w in W:
                qp.update(b=-w)
                qp.solve()
        for c, A, b, C, d in lp_data:
            n = len(c)
            free = np.full(n, np.inf)
            solver = piqp_solver()
            solver.setup(np.zeros((n, n)), c, A, b, C, None, d, -free, free)
            solver.solve()

    return replayed


def dense(matrix: np.ndarray | None) -> np.ndarray | None:
    """A matrix as PIQP's dense interface takes it (None stays None)."""
    return None if matrix is None else piqp_matrix(matrix, False)


def piqp_setup(program: QuadraticProgram) -> Any:
    """A dense PIQP solver set up with ``program`` (the library's settings)."""
    solver = piqp_solver()
    solver.setup(
        dense(program.P), program.c, dense(program.A), program.b,
        dense(program.G), None, program.h, program.x_lower, program.x_upper,
    )  # fmt: skip
    return solver


def lp_update_against_setup(assembly: Any, Q: np.ndarray) -> tuple[float, float]:
    """Median [s] of capacity-LP setup+solve and of update(A, G, b, h)+solve, on the
    capacity LPs a sweep sets up (``PiqpProblem``s named ``"capacity"``)."""
    captured: list[QuadraticProgram] = []

    def capture(init: Callable[..., None]) -> Callable[..., None]:
        def initialised(self: Any, program: QuadraticProgram, **kwargs: Any) -> None:
            if kwargs.get("name") == "capacity":
                captured.append(program)
            init(self, program, **kwargs)

        return initialised

    with patched(PiqpProblem, "__init__", capture):
        statics.sweep(assembly, Q, chunk_size=len(Q))
    if not captured:
        return float("nan"), float("nan")

    def setups() -> None:
        for program in captured:
            piqp_setup(program).solve()

    kept = piqp_setup(captured[0])

    def updates() -> None:
        for p in captured:
            kept.update(A=dense(p.A), b=p.b, G=dense(p.G), h_u=p.h)
            kept.solve()

    n = len(captured)
    return 1.0 / rate(setups, n, 3), 1.0 / rate(updates, n, 3)


def _noop(_: Any, i: int) -> int:
    return i


def _build(recipe: Callable[[], Any]) -> None:
    """Build the recipe's robot on a worker and keep it there (``distributed.built``),
    handing nothing back: ``client.run`` would otherwise pickle each worker's robot,
    meshes included, back to the client (about 20 s for two ur5_allegro)."""
    distributed.built(recipe)


def cluster_speedup(assembly: Any, Q: np.ndarray, chunk: int, repeats: int) -> dict[str, float]:
    """Serial and cluster rates, each the best of ``repeats`` runs, and the round trip of
    an empty task."""
    serial = rate(lambda: statics.sweep(assembly, Q, chunk_size=chunk), len(Q), repeats)
    client = distributed.local_client(2)
    try:
        recipe = functools.partial(robots.load, ROBOT)
        client.run(_build, recipe)  # every worker builds the robot before timing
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


def peer_jobs(assembly: Any, Q: np.ndarray) -> list[Job]:
    """The peers' inputs: each q, the contacts of the first placement, and the object
    at its pose in the hand's link at the first configuration."""
    model, data = assembly.model, assembly.model.createData()
    held = assembly.place_object(Q[0])
    pin.forwardKinematics(model, data, Q[0])
    hMo = data.oMi[model.getJointId(HAND_JOINT)].actInv(held.wMo)
    return [Job.carried(model, q, held, hMo, HAND_JOINT) for q in Q]


def peer_scripts(assembly: Any, design: Design, k: int) -> tuple[list[Any], str | None]:
    """The peers timed beside the sweep (Drake's when it imports), and why Drake is not."""
    model = assembly.model
    scripts: list[Any] = [cvxpy_script.CvxpyParametrized(model, design, k)]
    missing = drake_script.drake_missing()
    if missing is None:
        plant = drake_script.DrakeRobot(str(robots.spec.builtin_specs()[ROBOT]), model)
        scripts.insert(0, drake_script.DrakeUpdated(plant, design, k))
    return scripts, missing


def peer_rounds(
    assembly: Any,
    Q: np.ndarray,
    scripts: Sequence[Any],
    inputs: Mapping[str, Sequence[Any]],
    rounds: int,
) -> dict[str, Any]:
    """Interleaved rounds: the sweep of all of ``Q``, then each peer on its share (its
    prepared inputs, ``inputs[name]``)."""
    sweep_s: list[float] = []
    per_round: dict[str, list[float]] = {s.name: [] for s in scripts}
    calls: dict[str, list[float]] = {s.name: [] for s in scripts}
    for script in scripts:
        script.laps.clear()  # forget the answer checks
    for share in np.array_split(np.arange(len(Q)), rounds):
        start = time.perf_counter()
        statics.sweep(assembly, Q)
        sweep_s.append((time.perf_counter() - start) / len(Q))
        for script in scripts:
            jobs = inputs[script.name]
            for i in share:
                start = time.perf_counter()
                script(jobs[i])
                calls[script.name].append(time.perf_counter() - start)
            per_round[script.name].append(float(np.mean(calls[script.name][-len(share) :])))
    return {
        "sweep_per_configuration_s": sweep_s,
        "peers": {
            s.name: {
                "per_round_s": per_round[s.name],
                "median_call_s": float(np.median(calls[s.name])),
                "steps": s.laps.medians(s.steps),
            }
            for s in scripts
        },
    }


def measure_peers(assembly: Any, Q: np.ndarray, rounds: int) -> dict[str, Any]:
    """Check the peers against the sweep and the budget, then time them beside it."""
    load_before = os.getloadavg()[0]
    result = statics.sweep(assembly, Q)
    jobs = peer_jobs(assembly, Q)
    references = [
        Answer.of_budget(statics.torque_budget(assembly, q, result.held(i)), result[i].capacity)
        for i, q in enumerate(Q)
    ]
    options = statics.BudgetOptions()
    design = Design.of(options, assembly.model.gravity.linear, assembly.effort_limits)
    scripts, missing = peer_scripts(assembly, design, len(jobs[0].contacts))
    inputs = {s.name: [s.prepare(job) for job in jobs] for s in scripts}
    errors = {
        s.name: check(
            Method(s.name, s, lambda a, i: answer_error(a, references[i])),
            inputs[s.name],
            TOLERANCE,
        )
        for s in scripts
    }
    timed = peer_rounds(assembly, Q, scripts, inputs, rounds)
    for name, error in errors.items():
        timed["peers"][name]["error"] = error
    capacities = [capacity_value(result[i].capacity) for i in range(len(Q))]
    return {
        "configurations": len(Q),
        "rounds": rounds,
        "capacity_kg": [float(np.nanmin(capacities)), float(np.nanmax(capacities))],
        "drake_missing": missing,
        "load": [load_before, os.getloadavg()[0]],
        **timed,
    }


def measure(quick: bool) -> dict[str, Any]:
    """Rates, the peers, the floors, the cluster and the peak memory."""
    assembly = robots.load(ROBOT)
    n, repeats = (200, 1) if quick else (5000, 3)
    Q = configurations(assembly, n)
    held = assembly.place_object(Q[0])
    loop = rate(lambda: [statics.torque_budget(assembly, q, held) for q in Q], n, repeats)
    serial = rate(lambda: statics.sweep(assembly, Q, chunk_size=n), n, repeats)
    peers = measure_peers(assembly, Q[: 20 if quick else 2000], 1 if quick else 5)
    calls = recorded_calls(assembly, Q)
    floor = rate(lambda: replay(calls), n, repeats)
    piqp_floor = rate(piqp_every_problem(assembly, Q), n, repeats)
    lp_setup, lp_update = lp_update_against_setup(assembly, Q[: min(n, 500)])
    cluster = cluster_speedup(
        assembly,
        configurations(assembly, 1000 if quick else 100_000),
        250 if quick else 2000,
        repeats,
    )
    n_memory = 2_000 if quick else 1_000_000
    with tempfile.TemporaryDirectory() as folder:
        memory = peak_memory(n_memory, os.path.join(folder, "q.npy"))
    hyperstatic = passive_cost(200 if quick else 5000, repeats)
    return {
        "robot": ROBOT,
        "configurations": n,
        "loop": loop,
        "sweep": serial,
        "floor": floor,
        "piqp_setups": sum(c.name == "setup" for c in calls),
        "piqp_every_problem": piqp_floor,
        "lp_setup_s": lp_setup,
        "lp_update_s": lp_update,
        "peers": peers,
        "cluster": cluster,
        "peak_memory_bytes": memory,
        "n_memory": n_memory,
        "hyperstatic": hyperstatic,
        "load": os.getloadavg()[0],
    }


def passive_cost(n: int, repeats: int) -> dict[str, Any]:
    """The sweep of a hyperstatic grasp (panda: its pads' torsion pair) with the passive
    internal forces excluded (the default: one SVD per grasp, ``C f = 0`` in every
    problem) and allowed (no equality rows; the basis is still found): configurations/s."""
    assembly = robots.load(HYPERSTATIC_ROBOT)
    Q = configurations(assembly, n)
    return {
        "robot": HYPERSTATIC_ROBOT,
        "configurations": n,
        "exclude": rate(lambda: statics.sweep(assembly, Q), n, repeats),
        "allow": rate(
            lambda: statics.sweep(assembly, Q, passive_internal_forces="allow"), n, repeats
        ),
    }


def rates_table(data: Mapping[str, Any]) -> str:
    """Configurations per second of the loop, the sweep, its floors and the cluster."""
    loop, cluster = data["loop"], data["cluster"]
    rows = [
        ("torque_budget loop", loop, True),
        ("sweep (serial)", data["sweep"], True),
        ("its PIQP, LAPACK and Pinocchio calls, bare", data["floor"], True),
        ("PIQP for every problem + Pinocchio, bare", data["piqp_every_problem"], True),
        ("sweep, LocalCluster of 2", cluster["cluster"], False),
        ("sweep, serial (same configurations)", cluster["serial"], False),
    ]
    cells = [[name, f"{r:.0f}", f"{r / loop:.2f}x" if vs else ""] for name, r, vs in rows]
    return table(["method", "configurations/s", "vs loop"], cells)


def peers_section(peers: Mapping[str, Any]) -> tuple[str, tuple[float, float] | None]:
    """The peers' table and where their time goes; the sweep's time per configuration
    over Drake's updated programs', medians and minima over the rounds (None without
    Drake)."""
    sweep = float(np.median(peers["sweep_per_configuration_s"]))
    rows = [["statics.sweep", format_time(sweep), "", "1.00x", ""]]
    for name, p in peers["peers"].items():
        per = float(np.median(p["per_round_s"]))
        rows.append(
            [name, format_time(per), format_time(p["median_call_s"]), f"{per / sweep:.1f}x",
             f"{p['error']:.1e}"]
        )  # fmt: skip
    steps = [
        [name, ", ".join(f"{k} {format_time(v)}" for k, v in p["steps"].items())]
        for name, p in peers["peers"].items()
    ]
    low, high = peers["load"]
    missing = peers["drake_missing"]
    text = (
        f"### Side by side with the peers\n\n{peers['configurations']} configurations, "
        f"{peers['rounds']} interleaved rounds (capacities "
        f"{peers['capacity_kg'][0]:.3f} to {peers['capacity_kg'][1]:.3f} kg); load average "
        f"{low:.2f} before, {high:.2f} after.\n\n"
        + ("" if missing is None else f"Drake not measured: {missing}.\n\n")
        + table(["method", "per configuration", "median call", "/ sweep", "error"], rows)
        + "\nWhere the peers' time goes (medians per call):\n\n"
        + table(["method", "steps"], steps)
    )
    drake = peers["peers"].get(DRAKE_UPDATED)
    if drake is None:
        return text, None
    return text, (
        sweep / float(np.median(drake["per_round_s"])),
        min(peers["sweep_per_configuration_s"]) / min(drake["per_round_s"]),
    )


def render(data: Mapping[str, Any]) -> Rendered:
    """The rates, the peers, the notes; the sweep's targets."""
    n, cluster, memory = data["configurations"], data["cluster"], data["peak_memory_bytes"]
    peers_text, drake_ratio = peers_section(data["peers"])
    text = (
        f"{doc_body(__doc__)}\n"
        f"{n} configurations of {data['robot']}, capacity included; load average "
        f"{data['load']:.2f} at the end (`os.getloadavg`).\n\n"
        + rates_table(data)
        + f"\nPIQP problems set up by the serial sweep: {data['piqp_setups']} for {n} "
        "configurations (the other capacity LPs and min-norm forces are certified by kept "
        "active sets).\n\n"
        f"Capacity LP (dense PIQP): new setup + solve {data['lp_setup_s'] * 1e6:.0f} us, "
        f"update of its matrices + solve {data['lp_update_s'] * 1e6:.0f} us.\n\n"
        f"Scheduling overhead per chunk (empty task round trip): "
        f"{cluster['overhead_s'] * 1e3:.2f} ms.\n\n"
        f"Peak memory of a sweep of {data['n_memory']} memory-mapped configurations: "
        f"{memory / 2**20:.0f} MiB.\n\n" + hyperstatic_text(data["hyperstatic"]) + peers_text
    )
    return Rendered(text, targets(data, drake_ratio))


def hyperstatic_text(h: Mapping[str, Any]) -> str:
    """The hyperstatic grasp's sweep with its passive forces excluded and allowed."""
    return (
        f"Hyperstatic grasp ({h['robot']}, {h['configurations']} configurations): "
        f"{h['exclude']:.0f}/s with the passive internal forces excluded (the default), "
        f"{h['allow']:.0f}/s allowed.\n\n"
    )


def targets(data: Mapping[str, Any], drake_ratio: tuple[float, float] | None) -> list[Target]:
    """Rate, Drake, cluster and memory targets."""
    serial, cluster, memory = data["sweep"], data["cluster"], data["peak_memory_bytes"]
    drake_name = "sweep / Drake's updated programs, per configuration"
    if drake_ratio is None:
        drake = Target(drake_name, f"<= {DRAKE_GOAL:g}x", "not measured", False,
                       data["peers"]["drake_missing"])  # fmt: skip
    else:
        median, minimum = drake_ratio
        note = f"ur5_allegro, capacity included; ratio of the rounds' minima {minimum:.2f}x"
        drake = Target.at_most(drake_name, median, DRAKE_GOAL, note)
    return [
        Target(
            ">= 5000 configurations/s, one core", ">= 5000/s", f"{serial:.0f}/s", serial >= 5000
        ),
        drake,
        Target.at_least(
            "LocalCluster of 2 vs serial",
            cluster["cluster"] / cluster["serial"],
            1.6,
            "measure on an idle machine",
        ),
        Target(
            f"peak memory, {data['n_memory']} configurations",
            "< 1 GiB",
            f"{memory / 2**30:.2f} GiB",
            memory < 2**30,
        ),
        Target.at_most(
            f"hyperstatic {HYPERSTATIC_ROBOT}: sweep time, passive forces excluded / allowed",
            data["hyperstatic"]["allow"] / data["hyperstatic"]["exclude"],
            HYPERSTATIC_COST,
        ),
    ]
