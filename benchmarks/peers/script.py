"""What the peer scripts share: one configuration's inputs, the design cones, the
answer, and how an answer is compared with the library's.

The problem is the torque budget's with its default options (no task load): soft
fingers whose forces ``f_i = [f_x, f_y, f_z, m_z]`` lie in the 8-edge inner polyhedral
cones of ``mu / S`` and ``gamma / S`` (S = 2), written by hand here (no ``statics``
code): per contact the faces ``f_x cos(phi_j) + f_y sin(phi_j) <= (mu / S) cos(pi / n)
f_z`` with ``phi_j = (2 j + 1) pi / n`` (the n-gon with vertices at ``2 pi j / n``) and
``|m_z| <= (gamma / S) f_z``. Then

- min-norm forces: ``min f^T f`` s.t. ``G f = -w``, ``H f <= 0``, ``f_z >= 0``
  (``w = m [oRw g; 0]``, the object's weight in object axes);
- torques ``tau = g(q) + T f``, ``T = [J_c1^T B, ..., J_ck^T B]`` (LOCAL contact-frame
  Jacobians, ``B`` the soft-finger columns of a wrench ``[f; tau]``);
- capacity (the largest mass held): ``max y`` s.t. ``G f + y d = 0``, ``H f <= 0``,
  ``-limits <= g(q) + T f <= limits``, ``f_z >= 0``, ``y >= 0`` with
  ``d = [oRw g; 0]``.

Both scripts run Clarabel at the library's solver tolerance, 1e-9
(:data:`CLARABEL_SETTINGS`). Answers are compared with the library's to
:data:`TOLERANCE`: forces relative to max(1 N, largest force), torques relative to
max(1 N m, largest torque), capacity relative to max(capacity, 1 g).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from statics import BudgetOptions, Capacity, CapacityStatus, HeldObject, TorqueBudget
from statics.solvers import DEFAULT_EPS

#: Largest relative disagreement with the library's answer.
TOLERANCE = 1e-5
#: Largest disagreement of a peer's kinematics (g(q), T, contact poses) with Pinocchio's.
KINEMATICS_TOLERANCE = 1e-9
#: The soft-finger basis: the columns [f_x, f_y, f_z, m_z] of a wrench [f; tau].
BASIS = [0, 1, 2, 5]
#: Index of f_z in a contact's force.
NORMAL = 2
#: Capacities below this [kg] are compared absolutely.
SMALLEST_CAPACITY = 1e-3
#: Clarabel's tolerances in both scripts: the library's own solver tolerance
#: (``statics.solvers.DEFAULT_EPS``). At Clarabel's defaults (1e-8) the min-norm forces of
#: a grasp with an unloaded contact (at its cone's apex) are off by about 1.4e-5.
CLARABEL_SETTINGS = {
    "tol_gap_abs": DEFAULT_EPS,
    "tol_gap_rel": DEFAULT_EPS,
    "tol_feas": DEFAULT_EPS,
}


@dataclass(frozen=True)
class ScriptContact:
    """A contact as a script gets it: on a Pinocchio frame (``frame_id``, ``fMc``) and,
    for a URDF-only tool, on the child link of ``joint`` (``jMc``, 4 x 4)."""

    frame_id: int
    fMc: pin.SE3
    joint: str
    jMc: np.ndarray


@dataclass(frozen=True)
class Job:
    """One configuration: q (nq,) in Pinocchio's order, the contacts, and the object
    at ``wMo``, or (``wMo`` None) fixed at ``hMo`` in the child link of ``hand_joint``."""

    q: np.ndarray
    contacts: tuple[ScriptContact, ...]
    wMo: pin.SE3 | None
    hand_joint: str = ""
    hMo: pin.SE3 | None = None

    @classmethod
    def of(cls, model: pin.Model, q: np.ndarray, held: HeldObject) -> Job:
        """The inputs of a budget at q holding ``held``."""
        return cls(np.array(q), script_contacts(model, held), held.wMo)

    @classmethod
    def carried(
        cls, model: pin.Model, q: np.ndarray, held: HeldObject, hMo: pin.SE3, joint: str
    ) -> Job:
        """The inputs at q of a sweep that carries the object at ``hMo`` in ``joint``'s link."""
        return cls(np.array(q), script_contacts(model, held), None, joint, hMo)

    def in_hand(self) -> pin.SE3:
        """``hMo``, the object in the hand link, of a job that carries it."""
        if self.hMo is None:
            raise ValueError("this job's object is placed at wMo, not carried by the hand")
        return self.hMo


def script_contacts(model: pin.Model, held: HeldObject) -> tuple[ScriptContact, ...]:
    """The contacts of ``held``, on their frames and on their joints' child links."""
    contacts = []
    for c in held.contacts:
        frame = model.frames[c.frame_id]
        jMc = (frame.placement * c.fMc).homogeneous
        contacts.append(ScriptContact(c.frame_id, c.fMc, model.names[frame.parentJoint], jMc))
    return tuple(contacts)


@dataclass(frozen=True)
class Design:
    """The budget's constants: object mass [kg], gravity (3,), design friction ``mu / S``,
    ``gamma / S`` [m], cone edges and effort limits (nv,)."""

    mass: float
    gravity: np.ndarray
    mu: float
    gamma: float
    edges: int
    limits: np.ndarray

    @classmethod
    def of(cls, options: BudgetOptions, gravity: np.ndarray, limits: np.ndarray) -> Design:
        """The constants of the budget options (the defaults: no task load, soft fingers)."""
        if np.any(options.task_wrench) or options.min_normal_force or options.model.dim != 4:
            raise ValueError("the peer scripts do the default budget: soft fingers, no task load")
        return cls(
            options.object_mass,
            np.array(gravity),
            options.design_mu,
            options.design_gamma,
            options.edges,
            np.array(limits),
        )

    def faces(self, k: int) -> np.ndarray:
        """``H`` (k (n + 2), 4 k): the inner polyhedral soft-finger cones, ``H f <= 0``."""
        n = self.edges
        phi = (2 * np.arange(n) + 1) * np.pi / n
        H_c = np.zeros((n + 2, 4))
        H_c[:n, 0], H_c[:n, 1], H_c[:n, 2] = np.cos(phi), np.sin(phi), -self.mu * np.cos(np.pi / n)
        H_c[n:, 2], H_c[n, 3], H_c[n + 1, 3] = -self.gamma, 1.0, -1.0
        return np.kron(np.eye(k), H_c)


def normal_indices(k: int) -> np.ndarray:
    """Indices of the normal forces in ``f`` (k contacts)."""
    return 4 * np.arange(k) + NORMAL


@dataclass(frozen=True)
class Problem:
    """One configuration's data: grasp map ``G`` (6, m), weight per kg ``d`` (6,) (object
    axes), torque map ``T`` (nv, m) and gravity torques ``g`` (nv,), Pinocchio's order."""

    G: np.ndarray
    d: np.ndarray
    T: np.ndarray
    g: np.ndarray


@dataclass(frozen=True)
class Answer:
    """Min-norm forces (m,), torques (nv,) and capacity [kg] (nan: none is held)."""

    forces: np.ndarray
    tau: np.ndarray
    capacity: float

    @classmethod
    def of_budget(cls, budget: TorqueBudget, capacity: Capacity | None = None) -> Answer:
        """The library's answer (with ``capacity`` instead of the budget's, if given)."""
        value = capacity_value(budget.capacity if capacity is None else capacity)
        return cls(np.array(budget.forces.forces), np.array(budget.tau), value)


def capacity_value(capacity: Capacity | None) -> float:
    """A library capacity as a script's: its value, nan when no load is held, inf when
    unbounded; an error for a failed solve (the benchmarks' problems all solve)."""
    if capacity is None or capacity.status is CapacityStatus.SOLVER_FAILED:
        raise RuntimeError(f"the library's capacity is {capacity}")
    if capacity.status is CapacityStatus.NONE:
        return float("nan")
    return float("inf") if capacity.status is CapacityStatus.UNBOUNDED else capacity.value


def relative(a: np.ndarray, b: np.ndarray, floor: float) -> float:
    """Largest ``|a - b|`` relative to ``max(floor, max |b|)``."""
    return float(np.max(np.abs(a - b)) / max(floor, float(np.max(np.abs(b)))))


def answer_error(answer: Answer, reference: Answer) -> float:
    """The largest relative disagreement of ``answer`` with ``reference`` (module
    docstring); inf when only one of them holds no load."""
    a, b = answer.capacity, reference.capacity
    if np.isnan(a) or np.isnan(b) or np.isinf(a) or np.isinf(b):
        capacity = 0.0 if (np.isnan(a) and np.isnan(b)) or a == b else np.inf
    else:
        capacity = abs(a - b) / max(abs(b), SMALLEST_CAPACITY)
    forces = relative(answer.forces, reference.forces, 1.0)
    return max(forces, relative(answer.tau, reference.tau, 1.0), capacity)


class Laps:
    """Wall times of a script's steps [s], one dict per call."""

    def __init__(self) -> None:
        self.calls: list[dict[str, float]] = []
        self._last = 0.0

    def clear(self) -> None:
        """Forget the calls so far (the answer checks, the warm-up)."""
        self.calls.clear()

    def start(self) -> None:
        """A new call begins."""
        self.calls.append({})
        self._last = time.perf_counter()

    def lap(self, step: str) -> None:
        """The time since the last lap, added to ``step``."""
        now = time.perf_counter()
        laps = self.calls[-1]
        laps[step] = laps.get(step, 0.0) + now - self._last
        self._last = now

    def medians(self, steps: Sequence[str]) -> dict[str, float]:
        """Median time of each step over the calls so far, and of their sum (``total``)."""
        medians = {s: float(np.median([c.get(s, 0.0) for c in self.calls])) for s in steps}
        return medians | {"total": float(np.median([sum(c.values()) for c in self.calls]))}
