"""Does the object really stay in the hand? A MuJoCo check of a torque budget.

:func:`simulate_hold` builds the robot and the object in MuJoCo (see
:mod:`statics.sim.mujoco_model`), starts at the budget's ``q`` with the
object at its pose, and drives every joint with

    tau = clamp(tau_budget + kp (q_budget - q) - kd qdot, -limit, +limit)

(the clamp by the actuators' ``forcerange`` at the effort limits), with the budget's
task wrench applied to the object all along (MuJoCo's ``xfrc_applied``: world axes, at
its centre of mass, as the budget takes it). The
budget's torques alone are an open-loop input that nothing keeps in
equilibrium (a finger pressing on a sphere is unstable in position), so a
light joint impedance is added: ``kp`` = 5 N m/rad (N/m for prismatic
joints) and ``kd`` = 0.02 N m s/rad by default, small next to the contact
stiffness. Its share is reported as :attr:`HoldResult.feedback_ratio`.

The drift is the object's motion relative to the *palm*, the deepest body
every fingertip hangs from (the world for a fixed hand), so that an arm
swaying on its weak impedance does not count as slipping. The object is
*held* when, over the whole run, it moves less than 2 mm and turns less
than 2 degrees; it has *dropped* when it touches no robot geometry at the
end (or has moved more than :data:`DROP_DISTANCE`, which ends the run early);
otherwise it has *slipped*.
"""

from __future__ import annotations

import enum
import time
from dataclasses import dataclass
from typing import Any

import coal
import numpy as np
import pinocchio as pin

from statics.exceptions import InvalidValueError
from statics.geometry import RigidObject
from statics.manipulator.budget import TorqueBudget
from statics.manipulator.torques import hand_joint
from statics.sim.mujoco_model import (
    CONDIM,
    TIMESTEP,
    Friction,
    SimRobot,
    add_object,
    require_mujoco,
    robot_spec,
)
from statics.validation import as_real, check_instance, check_robot, freeze, read_only

#: Default joint impedance: stiffness [N m/rad or N/m] and damping [N m s/rad or N s/m].
KP, KD = 5.0, 0.02
#: Drift thresholds of a held object: translation [m] and rotation [rad].
TRANSLATION_THRESHOLD, ROTATION_THRESHOLD = 2e-3, np.deg2rad(2.0)
#: Drift [m] beyond which the object has fallen out of the hand (the run stops).
DROP_DISTANCE = 0.05
#: Interval [s] at which drift and feedback torques are sampled.
SAMPLE_PERIOD = 2e-3
#: Fraction of its effort limit at which an actuator counts as saturated (round-off).
SATURATED = 1.0 - 1e-9


class HoldStatus(enum.Enum):
    """What the object did in simulation."""

    HELD = "held"  # drift below both thresholds for the whole run
    SLIPPED = "slipped"  # drifted past a threshold, still touching the hand
    DROPPED = "dropped"  # out of the hand


@dataclass(frozen=True)
class HoldResult:
    """Outcome of :func:`simulate_hold`.

    Attributes:
        status: :class:`HoldStatus`.
        times: (n,) sample times [s].
        translation_drift: (n,) distance [m] of the object from its start, in the palm frame.
        rotation_drift: (n,) angle [rad] of the object's rotation from its start, palm frame.
        translation_threshold, rotation_threshold: the thresholds of ``HELD`` [m], [rad].
        feedback_ratio: largest impedance torque over the run (sampled), divided by
            the largest budget torque: ``max_t max_j |fb_j| / max_j |tau_j|``.
        feedback_peak: (nv,) largest ``|kp (q_ref - q) - kd qdot|`` of each joint [N m or N].
        saturated_joints: joints whose actuator sat at its effort limit at some sample.
        contact_names: the budget's contacts (fingertips).
        normal_forces: (k,) normal force [N] MuJoCo found at the end between the
            object and each fingertip's link.
        budget_normal_forces: (k,) the budget's normal forces [N].
        other_normal_force: total normal force [N] on the object from other links at the end.
        mu, gamma, condim: the contact friction simulated.
        kp, kd, timestep: the impedance gains and integration step [s].
        simulated_time: [s] (shorter than asked when the object dropped early).
        wall_times: ``{"build", "simulate", "total"}`` [s].
    """

    status: HoldStatus
    times: np.ndarray
    translation_drift: np.ndarray
    rotation_drift: np.ndarray
    translation_threshold: float
    rotation_threshold: float
    feedback_ratio: float
    feedback_peak: np.ndarray
    saturated_joints: tuple[str, ...]
    contact_names: tuple[str, ...]
    normal_forces: np.ndarray
    budget_normal_forces: np.ndarray
    other_normal_force: float
    mu: float
    gamma: float
    condim: int
    kp: float
    kd: float
    timestep: float
    simulated_time: float
    wall_times: dict[str, float]

    def __bool__(self) -> bool:
        return self.status is HoldStatus.HELD

    @property
    def max_translation_drift(self) -> float:
        """Largest translation drift [m] over the run."""
        return float(np.max(self.translation_drift))

    @property
    def max_rotation_drift(self) -> float:
        """Largest rotation drift [rad] over the run."""
        return float(np.max(self.rotation_drift))


def _object_geometry(
    budget: TorqueBudget, obj: RigidObject | None
) -> tuple[pin.SE3, coal.CollisionGeometry]:
    """World pose of the object's shape frame and its coal shape."""
    if obj is not None:
        return obj.wMs, obj.geometry
    shape = getattr(budget.held, "shape", None)
    radius, size = getattr(shape, "radius", None), getattr(shape, "size", None)
    if radius is not None:
        return budget.held.wMo, coal.Sphere(float(radius))
    if size is not None:
        return budget.held.wMo, coal.Box(*(float(s) for s in size))
    raise InvalidValueError(
        "obj",
        obj,
        "a RigidObject, since the budget's held object has no shape with a sphere "
        "radius or box size (robots.place_object gives one)",
    )


def _positive(name: str, value: object) -> float:
    number = as_real(name, value, "a finite real number > 0")
    if number <= 0.0:
        raise InvalidValueError(name, value, "a finite real number > 0")
    return number


@dataclass(frozen=True)
class _Settings:
    """The simulation's settings, checked."""

    duration: float
    friction: Friction
    kp: float
    kd: float
    translation_threshold: float
    rotation_threshold: float


def _settings(
    robot: object,
    budget: object,
    obj: object,
    duration: object,
    mu: object,
    gamma: object,
    gains: tuple[object, object],
    thresholds: tuple[object, object],
) -> _Settings:
    """Every argument of :func:`simulate_hold` checked before any work."""
    budget = check_instance("budget", budget, TorqueBudget, "a statics.TorqueBudget")
    check_budget_of(robot, budget)
    if obj is not None:
        check_instance("obj", obj, RigidObject, "a statics.RigidObject or None")
    kd = as_real("kd", gains[1], "a finite damping >= 0")
    if kd < 0.0:
        raise InvalidValueError("kd", gains[1], "a finite damping >= 0")
    options = budget.options
    if options.model.value not in CONDIM:
        raise InvalidValueError(
            "budget", options.model.value, "a grasp by friction (a rigid attachment cannot slip)"
        )
    mu = options.mu if mu is None else _positive("mu", mu)  # the true friction, not mu / S
    gamma = options.gamma if gamma is None else as_real("gamma", gamma, "a torsional friction")
    if gamma < 0.0:
        raise InvalidValueError("gamma", gamma, "a finite torsional friction >= 0 [m]")
    return _Settings(
        duration=_positive("duration", duration),
        friction=Friction(CONDIM[options.model.value], mu, gamma),
        kp=_positive("kp", gains[0]),
        kd=kd,
        translation_threshold=_positive("translation_threshold", thresholds[0]),
        rotation_threshold=_positive("rotation_threshold", thresholds[1]),
    )


def check_budget_of(robot: object, budget: TorqueBudget) -> None:
    """Refuse a robot that is not the one the budget was computed for."""
    model = check_robot("robot", robot)
    name = getattr(robot, "name", None)
    if name != budget.robot or model.nq != budget.q.size or model.nv != budget.tau.size:
        raise InvalidValueError(
            "robot", robot, f"the robot the budget was computed for ({budget.robot!r})"
        )


@dataclass(frozen=True)
class _Model:
    """The compiled MuJoCo model and data, and where the budget's joints and bodies are."""

    m: Any
    d: Any
    names: tuple[str, ...]
    qpos: np.ndarray
    dofs: np.ndarray
    actuators: np.ndarray
    q_ref: np.ndarray
    tau_ff: np.ndarray
    limits: np.ndarray
    palm_body: int
    object_body: int
    object_geom: int
    tip_bodies: list[int]

    def palm_pose(self) -> pin.SE3:
        """The object's pose in the palm frame, now."""
        d, palm, body = self.d, self.palm_body, self.object_body
        wMp = pin.SE3(d.xmat[palm].reshape(3, 3).copy(), d.xpos[palm].copy())
        wMo = pin.SE3(d.xmat[body].reshape(3, 3).copy(), d.xpos[body].copy())
        return wMp.actInv(wMo)


def _build(
    mujoco: Any, robot: SimRobot, budget: TorqueBudget, obj: RigidObject | None, s: _Settings
) -> _Model:
    """The robot and the object in MuJoCo at the budget's q, the torques applied."""
    model = robot.model
    spec = robot_spec(robot, budget.q, s.friction, s.kp, s.kd)
    wMb, shape = _object_geometry(budget, obj)
    add_object(spec, wMb, shape, pin.SE3.Identity(), budget.options.object_mass, s.friction)
    m = spec.compile()
    d = mujoco.MjData(m)
    names = tuple(model.names[j] for j in range(1, model.njoints))
    qpos = np.array([m.joint(n).qposadr[0] for n in names])
    actuators = np.array([m.actuator(n).id for n in names])
    iq = np.array([model.joints[j].idx_q for j in range(1, model.njoints)])
    iv = np.array([model.joints[j].idx_v for j in range(1, model.njoints)])
    d.qpos[qpos] = budget.q[iq]
    d.ctrl[actuators] = budget.tau[iv]
    object_body = m.body("object").id
    d.xfrc_applied[object_body] = budget.options.task_wrench  # world axes, at its centre
    mujoco.mj_forward(m, d)
    tip_joints = [model.frames[c.frame_id].parentJoint for c in budget.held.contacts]
    palm = hand_joint(model, [c.frame_id for c in budget.held.contacts])
    return _Model(
        m=m,
        d=d,
        names=names,
        qpos=qpos,
        dofs=np.array([m.joint(n).dofadr[0] for n in names]),
        actuators=actuators,
        q_ref=budget.q[iq],
        tau_ff=budget.tau[iv],
        limits=np.asarray(robot.effort_limits, dtype=float)[iv],
        palm_body=m.body(model.names[palm]).id if palm > 0 else 0,
        object_body=object_body,
        object_geom=m.geom("object").id,
        tip_bodies=[m.body(model.names[j]).id if j > 0 else 0 for j in tip_joints],
    )


@dataclass(frozen=True)
class _Run:
    """What the run recorded: sample times, drifts, feedback peaks, saturations."""

    times: np.ndarray
    translation: np.ndarray
    rotation: np.ndarray
    feedback_peak: np.ndarray
    saturated: np.ndarray


def _simulate(mujoco: Any, sim: _Model, s: _Settings) -> _Run:
    """Step for the duration (or until the object drops), sampling the drift."""
    m, d = sim.m, sim.d
    pMo_start = sim.palm_pose()
    chunk = max(1, round(SAMPLE_PERIOD / TIMESTEP))
    samples = max(1, round(s.duration / (chunk * TIMESTEP)))
    times, drift_p, drift_r = [], [], []
    feedback_peak = np.zeros(len(sim.names))
    saturated = np.zeros(len(sim.names), dtype=bool)
    for _ in range(samples):
        mujoco.mj_step(m, d, nstep=chunk)
        pMo = pMo_start.actInv(sim.palm_pose())
        times.append(d.time)
        drift_p.append(float(np.linalg.norm(pMo.translation)))
        drift_r.append(float(np.linalg.norm(pin.log3(pMo.rotation))))
        feedback = s.kp * (sim.q_ref - d.qpos[sim.qpos]) - s.kd * d.qvel[sim.dofs]
        feedback_peak = np.maximum(feedback_peak, np.abs(feedback))
        saturated |= np.abs(d.actuator_force[sim.actuators]) >= sim.limits * SATURATED
        if drift_p[-1] > DROP_DISTANCE:
            break
    return _Run(np.array(times), np.array(drift_p), np.array(drift_r), feedback_peak, saturated)


def _contact_forces(mujoco: Any, sim: _Model) -> tuple[np.ndarray, float, bool]:
    """The normal force on the object from each fingertip's body and from the others [N],
    and whether anything touches it, at the end."""
    m, d = sim.m, sim.d
    normal_forces, other = np.zeros(len(sim.tip_bodies)), 0.0
    wrench = np.zeros(6)
    touching = False
    for i in range(d.ncon):
        c = d.contact[i]
        if sim.object_geom not in (c.geom1, c.geom2):
            continue
        touching = True
        other_geom = c.geom2 if c.geom1 == sim.object_geom else c.geom1
        mujoco.mj_contactForce(m, d, i, wrench)
        body = int(m.geom_bodyid[other_geom])
        if body in sim.tip_bodies:
            normal_forces[sim.tip_bodies.index(body)] += wrench[0]
        else:
            other += wrench[0]
    return normal_forces, other, touching


def _status(run: _Run, touching: bool, s: _Settings) -> HoldStatus:
    if not touching or run.translation[-1] > DROP_DISTANCE:
        return HoldStatus.DROPPED
    held = np.max(run.translation) < s.translation_threshold
    if held and np.max(run.rotation) < s.rotation_threshold:
        return HoldStatus.HELD
    return HoldStatus.SLIPPED


def simulate_hold(
    robot: SimRobot,
    budget: TorqueBudget,
    duration: float = 2.0,
    *,
    obj: RigidObject | None = None,
    mu: float | None = None,
    gamma: float | None = None,
    kp: float = KP,
    kd: float = KD,
    translation_threshold: float = TRANSLATION_THRESHOLD,
    rotation_threshold: float = ROTATION_THRESHOLD,
) -> HoldResult:
    """Simulate the budget's grasp in MuJoCo for ``duration`` [s]: is the object held?

    Args:
        robot: the assembly the budget was computed for.
        budget: its torque budget (q, torques, object pose and mass, contacts).
        duration: simulated time [s].
        obj: the object's shape and pose; default: the budget's placement
            (``held.shape``: a sphere radius or box size, at ``held.wMo``).
            Its mass is always the budget's.
        mu, gamma: the physical friction [-] and torsional friction [m];
            default the budget's true ``mu`` and ``gamma`` (its forces lie in
            the cones of ``mu / S``, ``gamma / S``; the simulation uses the true ones).
        kp, kd: joint impedance around the budget's q (module docstring).
        translation_threshold, rotation_threshold: drift of a held object [m], [rad].

    Raises:
        MissingDependencyError: ``mujoco`` is not installed.
        InvalidValueError: not a budget, a budget of another robot, bad durations,
            gains or thresholds; an unsupported joint or shape; no object shape.
    """
    start = time.perf_counter()
    s = _settings(
        robot,
        budget,
        obj,
        duration,
        mu,
        gamma,
        (kp, kd),
        (translation_threshold, rotation_threshold),
    )
    mujoco = require_mujoco()
    sim = _build(mujoco, robot, budget, obj, s)
    build_time = time.perf_counter() - start
    run = _simulate(mujoco, sim, s)
    simulate_time = time.perf_counter() - start - build_time
    normal_forces, other, touching = _contact_forces(mujoco, sim)
    normal_index = budget.options.model.normal_index
    largest_ff = float(np.max(np.abs(sim.tau_ff)))
    freeze(run.times, run.translation, run.rotation, run.feedback_peak, normal_forces)
    return HoldResult(
        status=_status(run, touching, s),
        times=run.times,
        translation_drift=run.translation,
        rotation_drift=run.rotation,
        translation_threshold=s.translation_threshold,
        rotation_threshold=s.rotation_threshold,
        feedback_ratio=float(np.max(run.feedback_peak)) / largest_ff if largest_ff > 0 else np.inf,
        feedback_peak=run.feedback_peak,
        saturated_joints=tuple(n for n, b in zip(sim.names, run.saturated) if b),
        contact_names=tuple(c.name for c in budget.contacts),
        normal_forces=normal_forces,
        budget_normal_forces=read_only([c.force[normal_index] for c in budget.contacts]),
        other_normal_force=float(other),
        mu=s.friction.mu,
        gamma=s.friction.gamma,
        condim=s.friction.condim,
        kp=s.kp,
        kd=s.kd,
        timestep=TIMESTEP,
        simulated_time=float(sim.d.time),
        wall_times={
            "build": build_time,
            "simulate": simulate_time,
            "total": time.perf_counter() - start,
        },
    )
