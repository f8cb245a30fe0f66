"""The budget as a Drake script: ``MultibodyPlant`` kinematics and ``MathematicalProgram``.

Drake is optional and for the benchmarks only (``pip install drake``; the full run of
``quickstart.sh bench`` installs it): :func:`drake_missing` says why it cannot be used.

The plant (``MultibodyPlant(0.0)``, no scene graph) is parsed from the same
example-robot-data URDFs as the robot's spec (``robots/specs/<name>.toml``), each
further part welded at the frame and pose (``xyz``, ``rpy``) the spec mounts it at.
Per configuration: ``SetPositions``; ``CalcGravityGeneralizedForces`` (Drake's sign:
the generalized force of gravity, ``-g(q)``); per contact, the pose of its link
(``EvalBodyPoseInWorld``) times the contact's pose in it, and
``CalcJacobianSpatialVelocity`` of the contact point (rows ``[w; v]`` in world axes,
turned into the contact frame's ``[v; w]``); the grasp map's blocks from the contact
poses in the object frame (numpy: Drake has no wrench adjoint matrix). Drake orders
its joints differently from Pinocchio; the script works in Drake's order and hands
back ``g`` and ``T`` in Pinocchio's. Its inputs (q in Drake's order, the poses as
``RigidTransform``s, the contacts' bodies) are made before timing (:meth:`DrakeRobot.prepare`),
as a Drake script would hold them. :func:`kinematics_error` compares them, and the
contact poses, with Pinocchio's.

The min-norm QP and the capacity LP of :mod:`.script`: ``AddQuadraticCost``,
``AddLinearEqualityConstraint``, ``AddLinearConstraint`` (the cones; the torque
bounds two-sided) and ``AddBoundingBoxConstraint``; ``Solve`` picks Clarabel for the
QP and CLP for the LP (no Mosek licence); Clarabel at the library's tolerance
(:data:`.script.CLARABEL_SETTINGS`). scipy is installed with the library (without it
Drake pays a failed ``import scipy`` per constraint, about half its rebuild time). Two
variants:

- rebuilt: both programs built at every configuration and solved with ``Solve``;
- updated: both built once; per configuration, the coefficients that depend on q
  (``G`` and ``w``; ``[G d]``, ``T`` and the torque bounds) are replaced with
  ``UpdateCoefficients`` and the programs solved by the solvers ``Solve`` chose for
  them on the first configuration (``MakeSolver(ChooseBestSolver(prog))``).

Steps timed per call: ``kinematics`` (the plant calls and the numpy around them),
``build`` (the programs, or their updates) and ``solve`` (the solver calls and
reading the solution).
"""

from __future__ import annotations

import functools
import importlib
import logging
import sys
import types
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10
    import tomli as tomllib

from benchmarks.peers.cvxpy_script import pinocchio_problem
from benchmarks.peers.script import (
    BASIS,
    CLARABEL_SETTINGS,
    Answer,
    Design,
    Job,
    Laps,
    Problem,
    normal_indices,
)

#: The steps each call records.
STEPS = ("kinematics", "build", "solve")
#: The names the script uses, by pydrake module.
DRAKE_NAMES = {
    "pydrake.math": ("RigidTransform", "RollPitchYaw"),
    "pydrake.multibody.parsing": ("Parser",),
    "pydrake.multibody.plant": ("MultibodyPlant",),
    "pydrake.multibody.tree": ("JacobianWrtVariable",),
    "pydrake.solvers": (
        "ChooseBestSolver",
        "ClarabelSolver",
        "SolverOptions",
        "MakeSolver",
        "MathematicalProgram",
        "Solve",
        "SolutionResult",
    ),
}


@functools.cache
def drake() -> Any:
    """The pydrake names of :data:`DRAKE_NAMES` (imported on first use: Drake is optional).

    Raises:
        ImportError: Drake is not installed.
    """
    names = {}
    for module, attributes in DRAKE_NAMES.items():
        imported = importlib.import_module(module)
        names.update({a: getattr(imported, a) for a in attributes})
    return types.SimpleNamespace(**names)


def drake_missing() -> str | None:
    """None if pydrake imports, else why not."""
    try:
        drake()
    except (ImportError, OSError) as error:  # not installed, or a library it needs is missing
        return f"Drake cannot be imported ({error}); `pip install drake` to measure it"
    return None


def urdf_path(robot: str) -> str:
    """The URDF of an example-robot-data robot (its loader builds the Pinocchio model too)."""
    import example_robot_data

    return str(example_robot_data.robots_loader.ROBOTS[robot]().df_path)


class DrakeRobot:
    """A robot's ``MultibodyPlant`` and context, built from its spec's URDFs.

    Args:
        spec: the path of the robot's spec (``robots/specs/<name>.toml``).
        model: the robot's Pinocchio model (joint names, for the order of coordinates).
    """

    def __init__(self, spec: str, model: pin.Model) -> None:
        dk = drake()
        logging.getLogger("drake").setLevel(logging.ERROR)  # the URDFs' inertia, friction notes
        with open(spec, "rb") as file:
            parts = tomllib.load(file)["parts"]
        plant = dk.MultibodyPlant(0.0)
        parser = dk.Parser(plant)
        instances: list[Any] = []
        for part in parts:
            if set(part) - {"robot", "parent_frame", "xyz", "rpy"}:
                raise ValueError(f"{spec}: only example-robot-data parts are built in Drake")
            (instance,) = parser.AddModels(urdf_path(part["robot"]))
            root = root_body(plant, instance)
            if instances:  # mounted on the part before, as the spec says
                X = dk.RigidTransform(
                    dk.RollPitchYaw(part.get("rpy", [0.0] * 3)), part.get("xyz", [0.0] * 3)
                )
                parent = plant.GetFrameByName(part["parent_frame"], instances[-1])
                plant.WeldFrames(parent, root.body_frame(), X)
            elif root is not None:  # a base link that no URDF joint fixes: Pinocchio's fixed base
                plant.WeldFrames(plant.world_frame(), root.body_frame(), dk.RigidTransform())
            instances.append(instance)
        plant.Finalize()
        if plant.num_positions() != model.nq:
            raise ValueError(f"{spec}: {plant.num_positions()} positions in Drake, nq {model.nq}")
        self.plant, self.context = plant, plant.CreateDefaultContext()
        joints = [plant.GetJointByName(name) for name in list(model.names)[1:]]
        #: Drake's position (and velocity) index of each Pinocchio coordinate.
        self.order = np.array([j.position_start() for j in joints])
        self.bodies = {name: j.child_body() for name, j in zip(list(model.names)[1:], joints)}

    def prepare(self, job: Job) -> DrakeJob:
        """``job`` in Drake's terms (before timing: a Drake script would hold its inputs so)."""
        dk = drake()
        q = np.zeros(self.plant.num_positions())
        q[self.order] = job.q
        contacts = []
        for c in job.contacts:
            X_BC = dk.RigidTransform(c.jMc)
            contacts.append((self.bodies[c.joint], X_BC, X_BC.translation()))
        if job.wMo is not None:
            return DrakeJob(q, dk.RigidTransform(job.wMo.homogeneous), None, None, tuple(contacts))
        X_HO = dk.RigidTransform(job.in_hand().homogeneous)
        return DrakeJob(q, None, self.bodies[job.hand_joint], X_HO, tuple(contacts))

    def problem(self, design: Design, job: DrakeJob) -> Problem:
        """One configuration's ``G``, ``d``, ``T`` and ``g`` from the plant."""
        plant, context, order = self.plant, self.context, self.order
        plant.SetPositions(context, job.q)
        g = -plant.CalcGravityGeneralizedForces(context)[order]
        X_WO = job.X_WO
        if X_WO is None:
            X_WO = plant.EvalBodyPoseInWorld(context, job.hand) @ job.X_HO
        world, kV = plant.world_frame(), drake().JacobianWrtVariable.kV
        G, T = [], []
        for body, X_BC, p_BC in job.contacts:
            X_WC = plant.EvalBodyPoseInWorld(context, body) @ X_BC
            J = plant.CalcJacobianSpatialVelocity(
                context, kV, body.body_frame(), p_BC, world, world
            )
            R_WC = X_WC.rotation().matrix()
            J_c = np.vstack([R_WC.T @ J[3:], R_WC.T @ J[:3]])[:, order]  # [v; w], contact frame
            T.append(J_c.T[:, BASIS])
            G.append(grasp_block(X_WO.InvertAndCompose(X_WC).GetAsMatrix4()))
        d = np.concatenate([X_WO.rotation().matrix().T @ design.gravity, np.zeros(3)])
        return Problem(np.hstack(G), d, np.hstack(T), g)

    def contact_poses(self, job: DrakeJob) -> np.ndarray:
        """World poses (k, 4, 4) of the contact frames at the last configuration."""
        return np.array(
            [
                (self.plant.EvalBodyPoseInWorld(self.context, body) @ X_BC).GetAsMatrix4()
                for body, X_BC, _ in job.contacts
            ]
        )


@dataclass(frozen=True)
class DrakeJob:
    """One configuration in Drake's terms: q (Drake's order), the object's pose ``X_WO``
    or (``X_WO`` None) the hand's body and the object in it, ``X_HO``, and each
    contact's body, pose in it ``X_BC`` and position ``p_BC``."""

    q: np.ndarray
    X_WO: Any
    hand: Any
    X_HO: Any
    contacts: tuple[tuple[Any, Any, np.ndarray], ...]


@functools.cache
def solver_options() -> Any:
    """``SolverOptions`` with Clarabel's tolerances of :data:`.script.CLARABEL_SETTINGS`
    (CLP, a simplex method, has none to set)."""
    dk = drake()
    options = dk.SolverOptions()
    for name, value in CLARABEL_SETTINGS.items():
        options.SetOption(dk.ClarabelSolver.id(), name, value)
    return options


def root_body(plant: Any, instance: Any) -> Any:
    """The body of a model instance that no joint has as its child (its root link), or
    None when a URDF joint fixes it to the world already."""
    children = {plant.get_joint(j).child_body().index() for j in plant.GetJointIndices(instance)}
    roots = [b for b in plant.GetBodyIndices(instance) if b not in children]
    return plant.get_body(roots[0]) if roots else None


def grasp_block(oMc: np.ndarray) -> np.ndarray:
    """``G_i`` (6, 4): the soft-finger columns of ``[[R, 0], [hat(p) R, R]]`` (4 x 4 pose)."""
    R, p = oMc[:3, :3], oMc[:3, 3]
    block = np.zeros((6, 4))
    block[:3, :3] = R
    block[3:, :3] = np.cross(p, R, axis=0)
    block[3:, 3] = R[:, 2]
    return block


def kinematics_error(robot: DrakeRobot, model: pin.Model, design: Design, jobs: list[Job]) -> float:
    """Largest difference between the plant's ``g(q)``, ``T``, ``G`` and contact poses and
    Pinocchio's, over ``jobs``."""
    data, errors = model.createData(), [0.0]
    for job in jobs:
        prepared = robot.prepare(job)
        ours, theirs = pinocchio_problem(model, data, design, job), robot.problem(design, prepared)
        poses = np.array([(data.oMf[c.frame_id] * c.fMc).homogeneous for c in job.contacts])
        errors += [
            float(np.max(np.abs(getattr(ours, f) - getattr(theirs, f)))) for f in ("G", "T", "g")
        ]
        errors.append(float(np.max(np.abs(poses - robot.contact_poses(prepared)))))
    return max(errors)


class Programs:
    """The two programs of one configuration (or kept across them), their variables
    and the constraint bindings whose coefficients change with q."""

    def __init__(self, design: Design, p: Problem, H: np.ndarray, normal: np.ndarray) -> None:
        m, nv, limits = p.G.shape[1], p.T.shape[0], design.limits
        self.qp = drake().MathematicalProgram()
        self.f = self.qp.NewContinuousVariables(m, "f")
        self.qp.AddQuadraticCost(2.0 * np.eye(m), np.zeros(m), self.f, is_convex=True)
        self.equilibrium = self.qp.AddLinearEqualityConstraint(p.G, -design.mass * p.d, self.f)
        self.qp.AddLinearConstraint(H, np.full(len(H), -np.inf), np.zeros(len(H)), self.f)
        self.qp.AddBoundingBoxConstraint(0.0, np.inf, self.f[normal])
        self.lp = drake().MathematicalProgram()
        self.x = self.lp.NewContinuousVariables(m + 1, "x")  # (f, y)
        self.lp.AddLinearCost(np.r_[np.zeros(m), -1.0], 0.0, self.x)
        self.load = self.lp.AddLinearEqualityConstraint(np.c_[p.G, p.d], np.zeros(6), self.x)
        cones = np.c_[H, np.zeros(len(H))]
        self.lp.AddLinearConstraint(cones, np.full(len(H), -np.inf), np.zeros(len(H)), self.x)
        self.torques = self.lp.AddLinearConstraint(
            np.c_[p.T, np.zeros(nv)], -limits - p.g, limits - p.g, self.x
        )
        lower = np.full(m + 1, -np.inf)
        lower[normal] = lower[m] = 0.0
        self.lp.AddBoundingBoxConstraint(lower, np.full(m + 1, np.inf), self.x)

    def update(self, design: Design, p: Problem) -> None:
        """The coefficients of configuration ``p``."""
        limits, nv = design.limits, p.T.shape[0]
        self.equilibrium.evaluator().UpdateCoefficients(p.G, -design.mass * p.d)
        self.load.evaluator().UpdateCoefficients(np.c_[p.G, p.d], np.zeros(6))
        self.torques.evaluator().UpdateCoefficients(
            np.c_[p.T, np.zeros(nv)], -limits - p.g, limits - p.g
        )

    def answer(self, qp: Any, lp: Any, p: Problem) -> Answer:
        """The answer from the programs' results (``MathematicalProgramResult``)."""
        found = drake().SolutionResult
        if not qp.is_success():
            raise RuntimeError(f"Drake, forces: {qp.get_solution_result()}")
        status = lp.get_solution_result()
        if status not in (found.kSolutionFound, found.kInfeasibleConstraints):
            raise RuntimeError(f"Drake, capacity: {status}")
        f = qp.GetSolution(self.f)
        capacity = float(lp.GetSolution(self.x)[-1]) if lp.is_success() else float("nan")
        return Answer(f, p.g + p.T @ f, capacity)


class DrakeRebuilt:
    """Both programs built at every configuration and solved with ``Solve``."""

    name = "Drake, rebuilt"
    steps = STEPS

    def __init__(self, robot: DrakeRobot, design: Design, contacts: int) -> None:
        self.robot, self.design = robot, design
        self.H, self.normal = design.faces(contacts), normal_indices(contacts)
        self.laps = Laps()

    def prepare(self, job: Job) -> DrakeJob:
        """The inputs of one configuration as the script holds them."""
        return self.robot.prepare(job)

    def __call__(self, job: DrakeJob) -> Answer:
        """The budget at one configuration."""
        solve = drake().Solve
        self.laps.start()
        p = self.robot.problem(self.design, job)
        self.laps.lap("kinematics")
        programs = Programs(self.design, p, self.H, self.normal)
        self.laps.lap("build")
        options = solver_options()
        qp, lp = solve(programs.qp, None, options), solve(programs.lp, None, options)
        answer = programs.answer(qp, lp, p)
        self.laps.lap("solve")
        return answer


class DrakeUpdated:
    """Both programs built once; their coefficients updated at every configuration."""

    name = "Drake, updated"
    steps = STEPS

    def __init__(self, robot: DrakeRobot, design: Design, contacts: int) -> None:
        self.robot, self.design = robot, design
        self.H, self.normal = design.faces(contacts), normal_indices(contacts)
        self.programs: Programs | None = None
        self.solvers: tuple[Any, Any] = (None, None)
        self.laps = Laps()

    def prepare(self, job: Job) -> DrakeJob:
        """The inputs of one configuration as the script holds them."""
        return self.robot.prepare(job)

    def __call__(self, job: DrakeJob) -> Answer:
        """The budget at one configuration."""
        dk = drake()
        self.laps.start()
        p = self.robot.problem(self.design, job)
        self.laps.lap("kinematics")
        if self.programs is None:
            self.programs = Programs(self.design, p, self.H, self.normal)
            qp_prog, lp_prog = self.programs.qp, self.programs.lp
            self.solvers = (
                dk.MakeSolver(dk.ChooseBestSolver(qp_prog)),
                dk.MakeSolver(dk.ChooseBestSolver(lp_prog)),
            )
        else:
            self.programs.update(self.design, p)
        self.laps.lap("build")
        qp_solver, lp_solver = self.solvers
        qp = qp_solver.Solve(self.programs.qp, None, solver_options())
        lp = lp_solver.Solve(self.programs.lp, None, solver_options())
        answer = self.programs.answer(qp, lp, p)
        self.laps.lap("solve")
        return answer
