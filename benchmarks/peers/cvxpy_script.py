"""The budget as a Pinocchio + cvxpy script (Clarabel), what a user would write instead.

Kinematics with Pinocchio in the robot's ``pin.Model`` (a ``pin.Data`` of the
script's own): ``computeJointJacobians``, ``updateFramePlacements``, the LOCAL
Jacobian of each finger frame moved to its contact frame (``fMc^-1`` as an action
matrix), ``computeGeneralizedGravity``; the grasp map from the contact poses in the
object frame (``oMc.toDualActionMatrix()``); the min-norm QP and the capacity LP of
:mod:`.script` in cvxpy, solved by Clarabel at the library's tolerance
(:data:`.script.CLARABEL_SETTINGS`). Two variants:

- rebuilt: both problems built and compiled at every configuration;
- parametrized: built once with cvxpy ``Parameter``s (``G``, ``w``, ``T``, the torque
  bounds, ``d``), compiled on the first solve, then re-solved with new values.

Steps timed per call: ``kinematics`` (Pinocchio and the numpy around it), ``build``
(the cvxpy expressions, or the parameter values), ``compile`` (cvxpy's own
``compilation_time``) and ``solve`` (the rest of ``Problem.solve``: Clarabel and
reading the solution).
"""

from __future__ import annotations

from typing import Any

import cvxpy as cp
import numpy as np
import pinocchio as pin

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
STEPS = ("kinematics", "build", "compile", "solve")


def pinocchio_problem(model: pin.Model, data: pin.Data, design: Design, job: Job) -> Problem:
    """One configuration's ``G``, ``d``, ``T`` and ``g`` from Pinocchio."""
    q = job.q
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    g = pin.computeGeneralizedGravity(model, data, q).copy()
    if job.wMo is not None:
        wMo = job.wMo
    else:
        wMo = data.oMi[model.getJointId(job.hand_joint)] * job.in_hand()
    G, T = [], []
    for c in job.contacts:
        J_c = c.fMc.inverse().toActionMatrix() @ pin.getFrameJacobian(
            model, data, c.frame_id, pin.LOCAL
        )
        T.append(J_c.T[:, BASIS])
        G.append(wMo.actInv(data.oMf[c.frame_id] * c.fMc).toDualActionMatrix()[:, BASIS])
    d = np.concatenate([wMo.rotation.T @ design.gravity, np.zeros(3)])
    return Problem(np.hstack(G), d, np.hstack(T), g)


def solved(problem: cp.Problem, laps: Laps, what: str) -> None:
    """``problem`` solved by Clarabel, its compilation and solve timed; an error unless
    optimal (an infeasible capacity LP is an answer: the caller reads its status)."""
    laps.lap("build")
    problem.solve(solver=cp.CLARABEL, **CLARABEL_SETTINGS)
    compile_s = problem.compilation_time or 0.0
    laps.lap("solve")
    laps.calls[-1]["solve"] -= compile_s
    laps.calls[-1]["compile"] = laps.calls[-1].get("compile", 0.0) + compile_s
    if problem.status not in (cp.OPTIMAL, cp.INFEASIBLE) or (
        what == "forces" and problem.status != cp.OPTIMAL
    ):
        raise RuntimeError(f"cvxpy + Clarabel, {what}: {problem.status}")


def capacity_value(problem: cp.Problem, y: Any) -> float:
    """The capacity LP's optimum, nan when it is infeasible."""
    return float(y.value) if problem.status == cp.OPTIMAL else float("nan")


class CvxpyRebuilt:
    """Both problems built and compiled at every configuration."""

    name = "Pinocchio + cvxpy, rebuilt"
    steps = STEPS

    def __init__(self, model: pin.Model, design: Design, contacts: int) -> None:
        self.model, self.data, self.design = model, model.createData(), design
        self.H, self.normal = design.faces(contacts), normal_indices(contacts)
        self.laps = Laps()

    def prepare(self, job: Job) -> Job:
        """The inputs of one configuration as the script holds them (as they are)."""
        return job

    def __call__(self, job: Job) -> Answer:
        """The budget at one configuration."""
        self.laps.start()
        p = pinocchio_problem(self.model, self.data, self.design, job)
        self.laps.lap("kinematics")
        m, limits = p.G.shape[1], self.design.limits
        f = cp.Variable(m)
        constraints = [p.G @ f == -self.design.mass * p.d, self.H @ f <= 0, f[self.normal] >= 0]
        forces = cp.Problem(cp.Minimize(cp.sum_squares(f)), constraints)
        solved(forces, self.laps, "forces")
        x, y = cp.Variable(m), cp.Variable()
        capacity = cp.Problem(
            cp.Maximize(y),
            [
                p.G @ x + y * p.d == 0,
                self.H @ x <= 0,
                p.T @ x <= limits - p.g,
                -(p.T @ x) <= limits + p.g,
                x[self.normal] >= 0,
                y >= 0,
            ],
        )
        solved(capacity, self.laps, "capacity")
        f_value = np.array(f.value)
        return Answer(f_value, p.g + p.T @ f_value, capacity_value(capacity, y))


class CvxpyParametrized:
    """Both problems built once with ``Parameter``s and re-solved with new values."""

    name = "Pinocchio + cvxpy, Parameters"
    steps = STEPS

    def __init__(self, model: pin.Model, design: Design, contacts: int) -> None:
        self.model, self.data, self.design = model, model.createData(), design
        H, normal, m, nv = design.faces(contacts), normal_indices(contacts), 4 * contacts, model.nv
        self.G, self.w, self.d = cp.Parameter((6, m)), cp.Parameter(6), cp.Parameter(6)
        self.T, self.upper, self.lower = cp.Parameter((nv, m)), cp.Parameter(nv), cp.Parameter(nv)
        self.f, self.x, self.y = cp.Variable(m), cp.Variable(m), cp.Variable()
        self.forces = cp.Problem(
            cp.Minimize(cp.sum_squares(self.f)),
            [self.G @ self.f == -self.w, H @ self.f <= 0, self.f[normal] >= 0],
        )
        self.capacity = cp.Problem(
            cp.Maximize(self.y),
            [
                self.G @ self.x + self.y * self.d == 0,
                H @ self.x <= 0,
                self.T @ self.x <= self.upper,
                -(self.T @ self.x) <= self.lower,
                self.x[normal] >= 0,
                self.y >= 0,
            ],
        )
        self.laps = Laps()

    def prepare(self, job: Job) -> Job:
        """The inputs of one configuration as the script holds them (as they are)."""
        return job

    def __call__(self, job: Job) -> Answer:
        """The budget at one configuration."""
        self.laps.start()
        p = pinocchio_problem(self.model, self.data, self.design, job)
        self.laps.lap("kinematics")
        limits = self.design.limits
        self.G.value, self.w.value, self.d.value = p.G, self.design.mass * p.d, p.d
        solved(self.forces, self.laps, "forces")
        self.T.value, self.upper.value, self.lower.value = p.T, limits - p.g, limits + p.g
        solved(self.capacity, self.laps, "capacity")
        f_value = np.array(self.f.value)
        return Answer(f_value, p.g + p.T @ f_value, capacity_value(self.capacity, self.y))
