"""Properties on random valid and invalid inputs (hypothesis; profile ``ci`` by default,
``--hypothesis-profile=thorough`` for long runs).

- only StaticsError ever escapes the public API;
- OPTIMAL contact forces satisfy equilibrium and lie in the exact cones (stated tolerances);
- force closure and Ferrari-Canny epsilon agree on every grasp;
- closure verdicts do not change with the object frame (up to 1000 m away, any rotation),
  the unit of length, or a scaling of all wrenches; contact forces scale with the loads;
- results do not change when their inputs are mutated afterwards.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from statics import (
    ForceStatus,
    Grasp,
    StaticsError,
    contact_forces,
    evaluate_grasps,
    ferrari_canny,
    force_closure,
    in_cone,
    wrench_closure,
)

#: Equilibrium residual allowed for an OPTIMAL force, relative to the load (PIQP eps 1e-9).
EQUILIBRIUM_TOLERANCE = 1e-6
#: Relative change allowed in forces when every load is scaled (the QP is homogeneous;
#: PIQP's forces are accurate to about 1e-5 N, see DESIGN.md).
SCALING_TOLERANCE = 1e-3

seeds = st.integers(0, 2**32 - 1)
models = st.sampled_from(["point", "soft", "soft_elliptic"])
mus = st.floats(0.1, 2.0)
gammas = st.floats(1e-4, 1e-2)  # [m], for a grasp of about 5 cm
contact_counts = st.integers(2, 5)


def _grasp_arrays(seed: int, k: int, radius: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    points = rng.normal(size=(k, 3))
    points *= radius / np.linalg.norm(points, axis=1, keepdims=True)
    normals = -points / radius + 0.4 * rng.normal(size=(k, 3))
    return points, normals


def _pose(seed: int, distance: float) -> pin.SE3:
    rng = np.random.default_rng(seed)
    R = pin.exp3(rng.normal(size=3))
    direction = rng.normal(size=3)
    return pin.SE3(R, distance * direction / np.linalg.norm(direction))


@given(seed=seeds, k=contact_counts, model=models, mu=mus, gamma=gammas)
def test_closure_and_epsilon_agree(seed, k, model, mu, gamma):
    grasp = Grasp.from_points_normals(*_grasp_arrays(seed, k), model, mu, gamma)
    closure, epsilon = force_closure(grasp), ferrari_canny(grasp)
    assert closure.rank == epsilon.rank
    assert bool(closure) == (epsilon.value > 0.0), (closure, epsilon)


@given(
    seed=seeds,
    k=contact_counts,
    model=models,
    mu=mus,
    gamma=gammas,
    distance=st.sampled_from([0.0, 0.1, 10.0, 1000.0]),
    unit=st.sampled_from([1e-3, 1.0, 1e3]),
)
def test_closure_verdict_is_invariant_to_frame_and_unit(seed, k, model, mu, gamma, distance, unit):
    points, normals = _grasp_arrays(seed, k)
    grasp = Grasp.from_points_normals(points, normals, model, mu, gamma)
    reference = force_closure(grasp)
    assume(reference.margin > 1e-6 or not reference)  # away from the boundary of closure
    moved = force_closure(grasp.expressed_in(_pose(seed, distance)))
    scaled = force_closure(
        Grasp.from_points_normals(unit * points, normals, model, mu, unit * gamma)
    )
    assert moved.status is reference.status and scaled.status is reference.status
    assert moved.margin == pytest.approx(reference.margin, rel=1e-4, abs=1e-9)
    assert scaled.margin == pytest.approx(reference.margin, rel=1e-4, abs=1e-9)


@given(seed=seeds, k=contact_counts, mu=mus, gamma=gammas, exponent=st.integers(-12, 12))
def test_wrench_closure_is_invariant_to_scaling(seed, k, mu, gamma, exponent):
    grasp = Grasp.from_points_normals(*_grasp_arrays(seed, k), "soft", mu, gamma)
    W = grasp.primitive_wrenches()
    reference = wrench_closure(W)
    scaled = wrench_closure(10.0**exponent * W)
    torque_unit = wrench_closure(np.diag([1, 1, 1, 1e3, 1e3, 1e3]) @ W)
    assert scaled.status is reference.status is torque_unit.status
    assert scaled.margin == pytest.approx(reference.margin, rel=1e-6, abs=1e-12)


@given(
    seed=seeds,
    k=st.integers(3, 5),
    model=models,
    mu=st.floats(0.3, 2.0),
    gamma=gammas,
    load=st.lists(st.floats(-5, 5), min_size=6, max_size=6),
)
def test_optimal_forces_balance_and_lie_in_the_cones(seed, k, model, mu, gamma, load):
    grasp = Grasp.from_points_normals(*_grasp_arrays(seed, k), model, mu, gamma)
    w = np.array(load) * np.r_[1.0, 1.0, 1.0, 0.05, 0.05, 0.05]
    result = contact_forces(grasp, w)
    if result.status is not ForceStatus.OPTIMAL:
        return
    scale = max(1.0, float(np.abs(w).max()))
    assert np.abs(grasp.grasp_map() @ result.forces + w).max() <= EQUILIBRIUM_TOLERANCE * scale
    for contact, f in zip(grasp.contacts, grasp.split(result.forces)):
        assert in_cone(f, contact.model, contact.mu, contact.gamma, tol=1e-7 * scale)


@given(seed=seeds, factor=st.sampled_from([0.1, 10.0, 1e3]), unit=st.sampled_from([1e-3, 1e3]))
def test_forces_scale_with_the_loads_and_not_with_the_unit(seed, factor, unit):
    """Point contacts (forces only, so the min-norm objective has one unit): c w gives c f;
    lengths in another unit (points and torques scaled) give the same f.

    PIQP's tolerance is absolute (1e-9): loads 1000x smaller than newtons come back
    accurate to about 1e-4 relative only, so the factors start at 0.1."""
    points, normals = _grasp_arrays(seed, 4)
    grasp = Grasp.from_points_normals(points, normals, "point", 0.8)
    w = np.array([0.3, -0.2, -2.9, 0.01, -0.02, 0.005])
    reference = contact_forces(grasp, w)
    assume(reference.status is ForceStatus.OPTIMAL)
    size = float(np.abs(reference.forces).max())
    assume(size <= 10.0 * np.abs(w).max())  # a grasp that holds without huge squeezing
    robust = contact_forces(grasp, w, "max_margin", max_normal_force=10.0 * size)
    assume(robust.margin > 1e-3 * size)  # away from the boundary of feasibility
    scaled = contact_forces(grasp, factor * w)
    assert scaled.status is ForceStatus.OPTIMAL
    np.testing.assert_allclose(
        scaled.forces / factor, reference.forces, atol=SCALING_TOLERANCE * size / min(factor, 1.0)
    )
    in_unit = contact_forces(
        Grasp.from_points_normals(unit * points, normals, "point", 0.8),
        w * np.r_[1, 1, 1, [unit] * 3],
    )
    np.testing.assert_allclose(in_unit.forces, reference.forces, atol=SCALING_TOLERANCE * size)


@given(seed=seeds, k=contact_counts)
def test_results_do_not_change_when_inputs_are_mutated(seed, k):
    points, normals = _grasp_arrays(seed, k)
    grasp = Grasp.from_points_normals(points, normals, "soft", 0.5, 0.002)
    G = grasp.grasp_map().copy()
    batch = evaluate_grasps(points[None], normals[None])
    epsilon = batch.epsilon.copy()
    w = np.array([0.0, 0.0, -3.0, 0.0, 0.0, 0.0])
    forces = contact_forces(grasp, w)
    f = forces.forces.copy()
    points += 1.0
    normals *= -1.0
    w[:] = 100.0
    assert np.array_equal(grasp.grasp_map(), G)
    assert np.array_equal(batch.epsilon, epsilon)
    assert np.array_equal(forces.forces, f) and forces.w_ext[2] == -3.0


def _array(draw_value):
    return st.one_of(
        st.lists(draw_value, max_size=5),
        st.lists(st.lists(draw_value, max_size=4), max_size=4),
        st.lists(st.lists(st.lists(draw_value, max_size=3), max_size=3), max_size=3),
    )


junk_values = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(2**70), 2**70),
    st.text(max_size=2),
    st.none(),
    st.complex_numbers(max_magnitude=2),
    st.booleans(),
)


@given(points=_array(junk_values), normals=_array(junk_values), mu=junk_values)
def test_only_statics_errors_escape_the_grasp_api(points, normals, mu):
    for call in (
        lambda: Grasp.from_points_normals(points, normals, "point", mu),
        lambda: evaluate_grasps(points, normals, mu=0.5 if mu is None else mu),
        lambda: wrench_closure(points),
        lambda: contact_forces(Grasp.from_points_normals(np.eye(3), -np.eye(3)), points),
    ):
        try:
            call()
        except StaticsError:
            pass


# --- trajectories, sweeps and Dask addresses ----------------------------------------------

_ALLEGRO: dict[str, object] = {}


def _allegro():
    """The allegro hand, loaded once for these properties (hypothesis cannot take fixtures
    of another scope in every plugin version)."""
    if "robot" not in _ALLEGRO:
        import robots

        _ALLEGRO["robot"] = robots.load("allegro")
    return _ALLEGRO["robot"]


@given(data=st.binary(max_size=300), suffix=st.sampled_from([".csv", ".npy", ".txt"]))
def test_random_trajectory_files_give_a_trajectory_or_a_typed_error(tmp_path_factory, data, suffix):
    from statics.manipulator.trajectory import read_trajectory

    robot = _allegro()
    path = tmp_path_factory.mktemp("random") / f"q{suffix}"
    path.write_bytes(data)
    try:
        trajectory = read_trajectory(path, robot.model, robot.q_grasp)
    except StaticsError:
        return
    assert trajectory.Q.ndim == 2 and trajectory.Q.shape[1] == robot.model.nq
    assert len(trajectory.Q) >= 1 and np.isfinite(trajectory.Q).all()


@given(
    values=st.lists(
        st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=2, max_size=2),
        min_size=1,
        max_size=20,
    ),
    bom=st.booleans(),
)
def test_trajectory_csv_values_read_back_exactly(tmp_path_factory, values, bom):
    """Floats written with repr (any magnitude, negative zero too) read back bit for bit,
    into the joints named by the header, the others at their defaults."""
    from statics.manipulator.trajectory import read_trajectory

    robot = _allegro()
    text = "time,joint_3.0\n" + "".join(f"{t!r},{q!r}\n" for t, q in values)
    path = tmp_path_factory.mktemp("round") / "q.csv"
    path.write_bytes(text.encode("utf-8-sig" if bom else "utf-8"))
    trajectory = read_trajectory(path, robot.model, robot.q_grasp)
    expected = np.array(values)
    np.testing.assert_array_equal(trajectory.time, expected[:, 0])
    index = robot.model.idx_qs[robot.model.getJointId("joint_3.0")]
    np.testing.assert_array_equal(trajectory.Q[:, index], expected[:, 1])
    others = np.delete(trajectory.Q, index, axis=1)
    np.testing.assert_array_equal(
        others, np.delete(np.tile(robot.q_grasp, (len(values), 1)), index, axis=1)
    )


@given(
    dtype=st.sampled_from(["f8", "f4", "i4", "u1", "c16", "?", "U2", "S3", "f2"]),
    shape=st.lists(st.integers(0, 3), min_size=0, max_size=3).map(tuple),
    nq=st.booleans(),
)
def test_random_npy_arrays_give_a_trajectory_or_a_typed_error(tmp_path_factory, dtype, shape, nq):
    from statics.manipulator.trajectory import read_trajectory

    robot = _allegro()
    if nq and len(shape) == 2:
        shape = (shape[0], robot.model.nq)
    array = np.zeros(shape, dtype=dtype)
    path = tmp_path_factory.mktemp("npy") / "q.npy"
    np.save(path, array)
    try:
        trajectory = read_trajectory(path, robot.model, robot.q_grasp)
    except StaticsError:
        return
    assert array.dtype.kind in "iuf", array.dtype  # never complex, bool, strings
    assert trajectory.Q.shape == shape and shape[0] >= 1
    np.testing.assert_array_equal(trajectory.Q, array.astype(float))


@given(
    address=st.one_of(
        st.text(max_size=30), st.from_regex(r"\A(tcp://)?[a-z0-9.\[\]:]{0,20}:\d{0,6}\Z")
    )
)
def test_scheduler_addresses_are_refused_or_well_formed(address):
    from statics.distributed import SCHEMES, check_address

    try:
        checked = check_address("scheduler", address)
    except StaticsError:
        return
    scheme, _, location = checked.rpartition("://")
    assert (scheme or "tcp") in SCHEMES and not any(c.isspace() for c in checked)
    if scheme != "inproc":
        host, _, port = location.rpartition(":")
        assert host and 1 <= int(port) <= 65535
