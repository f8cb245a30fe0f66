"""Does the object really stay in the hand? A MuJoCo check of a torque budget.

:func:`simulate_hold` builds the robot and the object in MuJoCo (see
:mod:`statics.sim.mujoco_model`), starts at the budget's ``q`` with the
object at its pose, and drives every joint with

    tau = clamp(tau_budget + kp (q_budget - q) - kd qdot, -limit, +limit)

(the clamp by the actuators' ``forcerange`` at the effort limits). The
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

import coal
import numpy as np
import pinocchio as pin

from statics.exceptions import InvalidValueError
from statics.geometry import RigidObject
from statics.manipulator.budget import TorqueBudget
from statics.sim.mujoco_model import (
    CONDIM,
    TIMESTEP,
    Friction,
    SimRobot,
    add_object,
    common_ancestor,
    require_mujoco,
    robot_spec,
)
from statics.validation import read_only

#: Default joint impedance: stiffness [N m/rad or N/m] and damping [N m s/rad or N s/m].
KP, KD = 5.0, 0.02
#: Drift thresholds of a held object: translation [m] and rotation [rad].
TRANSLATION_THRESHOLD, ROTATION_THRESHOLD = 2e-3, np.deg2rad(2.0)
#: Drift [m] beyond which the object has fallen out of the hand (the run stops).
DROP_DISTANCE = 0.05
#: Interval [s] at which drift and feedback torques are sampled.
SAMPLE_PERIOD = 2e-3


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


def _positive(name: str, value: float) -> float:
    value = float(value)
    if not np.isfinite(value) or value <= 0.0:
        raise InvalidValueError(name, value, "a finite value > 0")
    return value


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
        InvalidValueError: bad durations, gains or thresholds; an unsupported
            joint or shape; no object shape.
    """
    start = time.perf_counter()
    mujoco = require_mujoco()
    duration = _positive("duration", duration)
    kp, kd = _positive("kp", kp), float(kd)
    if not np.isfinite(kd) or kd < 0.0:
        raise InvalidValueError("kd", kd, "a finite damping >= 0")
    translation_threshold = _positive("translation_threshold", translation_threshold)
    rotation_threshold = _positive("rotation_threshold", rotation_threshold)
    contact = budget.forces.grasp.contacts[0]
    mu = budget.mu if mu is None else _positive("mu", mu)  # the true friction, not mu / S
    gamma = budget.gamma if gamma is None else float(gamma)
    if not np.isfinite(gamma) or gamma < 0.0:
        raise InvalidValueError("gamma", gamma, "a finite torsional friction >= 0 [m]")
    friction = Friction(CONDIM[contact.model.value], mu, gamma)

    model = robot.model
    spec = robot_spec(robot, budget.q, friction, kp, kd)
    wMb, shape = _object_geometry(budget, obj)
    add_object(spec, wMb, shape, pin.SE3.Identity(), budget.object_mass, friction)
    m = spec.compile()
    d = mujoco.MjData(m)
    names = [model.names[j] for j in range(1, model.njoints)]
    qpos = np.array([m.joint(n).qposadr[0] for n in names])
    dofs = np.array([m.joint(n).dofadr[0] for n in names])
    actuators = np.array([m.actuator(n).id for n in names])
    iq = np.array([model.joints[j].idx_q for j in range(1, model.njoints)])
    iv = np.array([model.joints[j].idx_v for j in range(1, model.njoints)])
    d.qpos[qpos] = budget.q[iq]
    d.ctrl[actuators] = budget.tau[iv]
    mujoco.mj_forward(m, d)

    tip_joints = [model.frames[c.frame_id].parentJoint for c in budget.held.contacts]
    palm = common_ancestor(model, tip_joints)
    palm_body = m.body(model.names[palm]).id if palm > 0 else 0
    object_body, object_geom = m.body("object").id, m.geom("object").id

    def palm_pose() -> pin.SE3:
        wMp = pin.SE3(d.xmat[palm_body].reshape(3, 3).copy(), d.xpos[palm_body].copy())
        wMo = pin.SE3(d.xmat[object_body].reshape(3, 3).copy(), d.xpos[object_body].copy())
        return wMp.actInv(wMo)

    pMo_start = palm_pose()
    limits = np.asarray(robot.effort_limits, dtype=float)[iv]
    q_ref, tau_ff = budget.q[iq], budget.tau[iv]
    build_time = time.perf_counter() - start

    t = time.perf_counter()
    chunk = max(1, round(SAMPLE_PERIOD / TIMESTEP))
    samples = max(1, round(duration / (chunk * TIMESTEP)))
    times, drift_p, drift_r = [], [], []
    feedback_peak = np.zeros(len(names))
    saturated = np.zeros(len(names), dtype=bool)
    for _ in range(samples):
        mujoco.mj_step(m, d, nstep=chunk)
        pMo = pMo_start.actInv(palm_pose())
        times.append(d.time)
        drift_p.append(float(np.linalg.norm(pMo.translation)))
        drift_r.append(float(np.linalg.norm(pin.log3(pMo.rotation))))
        feedback = kp * (q_ref - d.qpos[qpos]) - kd * d.qvel[dofs]
        feedback_peak = np.maximum(feedback_peak, np.abs(feedback))
        saturated |= np.abs(d.actuator_force[actuators]) >= limits * (1.0 - 1e-9)
        if drift_p[-1] > DROP_DISTANCE:
            break
    simulate_time = time.perf_counter() - t

    tip_bodies = [m.body(model.names[j]).id if j > 0 else 0 for j in tip_joints]
    normal_forces, other = np.zeros(len(tip_bodies)), 0.0
    wrench = np.zeros(6)
    touching = False
    for i in range(d.ncon):
        c = d.contact[i]
        if object_geom not in (c.geom1, c.geom2):
            continue
        touching = True
        other_geom = c.geom2 if c.geom1 == object_geom else c.geom1
        mujoco.mj_contactForce(m, d, i, wrench)
        body = int(m.geom_bodyid[other_geom])
        if body in tip_bodies:
            normal_forces[tip_bodies.index(body)] += wrench[0]
        else:
            other += wrench[0]
    translation = np.array(drift_p)
    rotation = np.array(drift_r)
    if not touching or translation[-1] > DROP_DISTANCE:
        status = HoldStatus.DROPPED
    elif np.max(translation) < translation_threshold and np.max(rotation) < rotation_threshold:
        status = HoldStatus.HELD
    else:
        status = HoldStatus.SLIPPED
    normal_index = contact.model.normal_index
    budget_normals = np.array([c.force[normal_index] for c in budget.contacts])
    largest_ff = float(np.max(np.abs(tau_ff)))
    joint_names = tuple(names)
    return HoldResult(
        status=status,
        times=read_only(np.array(times)),
        translation_drift=read_only(translation),
        rotation_drift=read_only(rotation),
        translation_threshold=translation_threshold,
        rotation_threshold=rotation_threshold,
        feedback_ratio=float(np.max(feedback_peak)) / largest_ff if largest_ff > 0 else np.inf,
        feedback_peak=read_only(feedback_peak),
        saturated_joints=tuple(n for n, s in zip(joint_names, saturated) if s),
        contact_names=tuple(c.name for c in budget.contacts),
        normal_forces=read_only(normal_forces),
        budget_normal_forces=read_only(budget_normals),
        other_normal_force=float(other),
        mu=mu,
        gamma=gamma,
        condim=friction.condim,
        kp=kp,
        kd=kd,
        timestep=TIMESTEP,
        simulated_time=float(d.time),
        wall_times={
            "build": build_time,
            "simulate": simulate_time,
            "total": time.perf_counter() - start,
        },
    )
