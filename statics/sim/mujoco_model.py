"""A MuJoCo model of a robot assembly and a held object, built in Python with ``MjSpec``.

The model is made from the assembly's own Pinocchio model and coal collision
geometry (no URDF round trip):

- one body per Pinocchio joint, named after it, placed at the joint's
  placement in its parent, with the joint's inertia (mass, centre of mass,
  rotational inertia). Inertias that violate the triangle inequality (the
  Allegro URDF's do) have their principal moments raised to their mean, as
  MuJoCo's ``balanceinertia`` does;
- revolute and prismatic joints (x, y, z or unaligned axes) with the model's
  position limits; no joint damping, friction or armature (the URDF's joint
  damping and friction, 3-10 and 5-12 N m on the Allegro hand, would hold
  anything on their own);
- spheres, boxes, capsules, cylinders and meshes (coal ``Convex`` or BVH
  vertices; MuJoCo collides with their convex hulls) from the collision
  model. Robot geometry collides with the object only, not with itself;
- one actuator per joint, force ``tau_ff + kp (q_ref - q) - kd qdot``
  (``ctrl`` = ``tau_ff``, the rest MuJoCo's affine bias), clamped at the
  effort limit by ``forcerange``;
- the object: a free body with one geom carrying its mass.

Contacts (see :data:`TIMESTEP` and the constants below): elliptic friction
cones; ``condim`` 1 (frictionless), 3 (point) or 4 (soft: sliding friction
``mu`` and torsional friction ``gamma``, a length, MuJoCo's condim-4 elliptic
cone ``(f_t1^2 + f_t2^2) / mu^2 + m_z^2 / gamma^2 <= f_n^2``); ``impratio``
10 (stiff friction relative to the normal direction); stiff contacts
(``solref`` time constant 1 ms, ``solimp`` 0.95-0.99), which MuJoCo's default
softness would replace by a slow creep.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from types import ModuleType
from typing import Any, Protocol

import coal
import numpy as np
import pinocchio as pin

from statics.exceptions import InvalidValueError, MissingDependencyError

#: Integration step [s]; small, so that the stiff contacts below stay stable.
TIMESTEP = 2e-4
#: Ratio of frictional to normal constraint impedance (MuJoCo's ``impratio``).
IMPRATIO = 10.0
#: MuJoCo ``solref`` of every contact: time constant [s] and damping ratio.
SOLREF = (1e-3, 1.0)
#: MuJoCo ``solimp`` of every contact.
SOLIMP = (0.95, 0.99, 1e-3, 0.5, 2.0)
#: Bounds on moving bodies' mass [kg] and principal moments [kg m^2] (virtual links).
MIN_MASS, MIN_INERTIA = 1e-6, 1e-10
#: Pinocchio joint types handled: short name -> (MuJoCo joint kind, fixed axis or None).
_JOINTS: dict[str, tuple[str, tuple[float, float, float] | None]] = {
    "JointModelRX": ("hinge", (1.0, 0.0, 0.0)),
    "JointModelRY": ("hinge", (0.0, 1.0, 0.0)),
    "JointModelRZ": ("hinge", (0.0, 0.0, 1.0)),
    "JointModelRevoluteUnaligned": ("hinge", None),
    "JointModelPX": ("slide", (1.0, 0.0, 0.0)),
    "JointModelPY": ("slide", (0.0, 1.0, 0.0)),
    "JointModelPZ": ("slide", (0.0, 0.0, 1.0)),
    "JointModelPrismaticUnaligned": ("slide", None),
}
#: Contact model -> MuJoCo ``condim``.
CONDIM = {"frictionless": 1, "point": 3, "soft": 4, "soft_elliptic": 4}


def require_mujoco() -> ModuleType:
    """The ``mujoco`` module; :class:`MissingDependencyError` if it is not installed."""
    try:
        return importlib.import_module("mujoco")
    except ImportError as error:
        raise MissingDependencyError("mujoco", "sim") from error


class SimRobot(Protocol):
    """What the MuJoCo model needs of a robot (``robots.Assembly`` is one)."""

    @property
    def model(self) -> pin.Model: ...
    @property
    def collision_model(self) -> pin.GeometryModel: ...
    @property
    def effort_limits(self) -> np.ndarray: ...


@dataclass(frozen=True)
class Friction:
    """Contact friction in MuJoCo: ``condim``, sliding ``mu`` [-], torsional ``gamma`` [m]."""

    condim: int
    mu: float
    gamma: float

    @property
    def coefficients(self) -> list[float]:
        """MuJoCo's geom ``friction`` (sliding, torsional, rolling)."""
        return [self.mu, self.gamma, 0.0]


def _quat(R: np.ndarray) -> list[float]:
    """MuJoCo quaternion ``(w, x, y, z)`` of a rotation matrix."""
    q = pin.Quaternion(R)
    return [q.w, q.x, q.y, q.z]


def balanced_inertia(inertia: np.ndarray) -> np.ndarray:
    """``inertia`` (3 x 3) with principal moments meeting the triangle inequality ``a + b >= c``.

    Where some moment exceeds the sum of the other two, all three become
    their mean (MuJoCo's ``balanceinertia``); the principal axes are kept.
    Moments are floored at :data:`MIN_INERTIA`.
    """
    moments, axes = np.linalg.eigh(0.5 * (inertia + inertia.T))
    if moments[0] + moments[1] < moments[2]:
        moments = np.full(3, moments.mean())
    moments = np.maximum(moments, MIN_INERTIA)
    return axes @ np.diag(moments) @ axes.T


def _full_inertia(inertia: np.ndarray) -> list[float]:
    i = inertia
    return [i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]]


def add_coal_geom(
    spec: Any, body: Any, name: str, shape: coal.CollisionGeometry, bMg: pin.SE3
) -> Any:
    """A MuJoCo geom on ``body`` for a coal shape placed at ``bMg`` in the body frame.

    Raises:
        InvalidValueError: a shape other than sphere, box, capsule, cylinder,
            convex or BVH mesh.
    """
    mujoco = require_mujoco()
    kinds = mujoco.mjtGeom
    geom = body.add_geom(name=name, pos=bMg.translation.tolist(), quat=_quat(bMg.rotation))
    if isinstance(shape, coal.Sphere):
        geom.type, geom.size = kinds.mjGEOM_SPHERE, [shape.radius, 0.0, 0.0]
    elif isinstance(shape, coal.Box):
        geom.type, geom.size = kinds.mjGEOM_BOX, list(shape.halfSide)
    elif isinstance(shape, coal.Capsule):
        geom.type, geom.size = kinds.mjGEOM_CAPSULE, [shape.radius, shape.halfLength, 0.0]
    elif isinstance(shape, coal.Cylinder):
        geom.type, geom.size = kinds.mjGEOM_CYLINDER, [shape.radius, shape.halfLength, 0.0]
    elif isinstance(shape, (coal.ConvexBase, coal.BVHModelBase)):
        points = shape.points() if isinstance(shape, coal.ConvexBase) else shape.vertices()
        spec.add_mesh(name=f"{name}_mesh", uservert=np.asarray(points).ravel().tolist())
        geom.type, geom.meshname = kinds.mjGEOM_MESH, f"{name}_mesh"
    else:
        raise InvalidValueError(
            f"geometry of {name!r}",
            type(shape).__name__,
            "a coal Sphere, Box, Capsule, Cylinder, Convex or BVH mesh",
        )
    return geom


def robot_spec(
    robot: SimRobot,
    q_ref: np.ndarray,
    friction: Friction,
    kp: float,
    kd: float,
) -> Any:
    """An ``MjSpec`` of the robot: bodies, joints, geoms and impedance actuators.

    Bodies and joints are named after the Pinocchio joints, actuators too.

    Raises:
        InvalidValueError: a joint type other than one-dof revolute or prismatic.
    """
    mujoco = require_mujoco()
    model = robot.model
    spec = mujoco.MjSpec()
    spec.option.timestep = TIMESTEP
    spec.option.gravity = model.gravity.linear.tolist()
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = IMPRATIO
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.compiler.degree = False  # joint ranges in radians, as in Pinocchio
    spec.compiler.boundmass, spec.compiler.boundinertia = MIN_MASS, MIN_INERTIA
    bodies: list[Any] = [spec.worldbody]
    for j in range(1, model.njoints):
        joint_model = model.joints[j]
        kind_axis = _JOINTS.get(joint_model.shortname())
        if kind_axis is None:
            raise InvalidValueError(
                f"joint {model.names[j]!r}",
                joint_model.shortname(),
                f"one of {sorted(_JOINTS)} for the MuJoCo model",
            )
        kind, fixed_axis = kind_axis
        axis = list(fixed_axis) if fixed_axis is not None else joint_model.extract().axis.tolist()
        placement = model.jointPlacements[j]
        name = model.names[j]
        body = bodies[model.parents[j]].add_body(
            name=name, pos=placement.translation.tolist(), quat=_quat(placement.rotation)
        )
        inertia = model.inertias[j]
        body.explicitinertial = True
        body.mass = max(float(inertia.mass), MIN_MASS)
        body.ipos = inertia.lever.tolist()
        body.fullinertia = _full_inertia(balanced_inertia(inertia.inertia))
        iq, iv = joint_model.idx_q, joint_model.idx_v
        lower, upper = model.lowerPositionLimit[iq], model.upperPositionLimit[iq]
        body.add_joint(
            name=name,
            type=mujoco.mjtJoint.mjJNT_HINGE if kind == "hinge" else mujoco.mjtJoint.mjJNT_SLIDE,
            axis=axis,
            range=[lower, upper] if np.isfinite(lower) and np.isfinite(upper) else [0.0, 0.0],
            limited=bool(np.isfinite(lower) and np.isfinite(upper)),
        )
        limit = float(robot.effort_limits[iv])
        actuator = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        actuator.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        actuator.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        actuator.gainprm[0] = 1.0
        actuator.biasprm[:3] = [kp * float(q_ref[iq]), -kp, -kd]
        actuator.ctrllimited = False
        actuator.forcelimited = True
        actuator.forcerange = [-limit, limit]
        bodies.append(body)
    for geometry in robot.collision_model.geometryObjects:
        geom = add_coal_geom(
            spec,
            bodies[geometry.parentJoint],
            geometry.name,
            geometry.geometry,
            geometry.placement,
        )
        _set_contact(geom, friction, contype=1, conaffinity=0)
    return spec


def _set_contact(geom: Any, friction: Friction, contype: int, conaffinity: int) -> None:
    geom.contype, geom.conaffinity = contype, conaffinity
    geom.condim = friction.condim
    geom.friction = friction.coefficients
    geom.solref = list(SOLREF)
    geom.solimp = list(SOLIMP)


def add_object(
    spec: Any,
    wMb: pin.SE3,
    shape: coal.CollisionGeometry,
    bMg: pin.SE3,
    mass: float,
    friction: Friction,
) -> Any:
    """The object: a free body at ``wMb`` with one geom (shape at ``bMg``) of ``mass`` [kg].

    MuJoCo computes the inertia from the shape at uniform density.
    """
    body = spec.worldbody.add_body(
        name="object", pos=wMb.translation.tolist(), quat=_quat(wMb.rotation)
    )
    body.add_freejoint(name="object")
    geom = add_coal_geom(spec, body, "object", shape, bMg)
    geom.mass = max(float(mass), MIN_MASS)
    _set_contact(geom, friction, contype=1, conaffinity=1)
    return body
