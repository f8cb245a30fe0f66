"""Hyperstatic grasps: the internal contact forces that no joint produces.

Joint torques are ``tau = g(q) + T f`` (:mod:`statics.manipulator.torques`) and the
object's equilibrium is ``G f = -w_ext``. Contact forces in ``N(G) ∩ N(T)`` are
internal (they leave the object in equilibrium) and invisible to every joint:
rigid-body statics cannot say how large they are, and the motors cannot set them;
only a mechanical preload or compliance can. Such grasps are *hyperstatic* and those
internal forces *passive* (Prattichizzo and Trinkle, "Grasping", Springer Handbook
of Robotics, 2nd ed., 2016, sec. 38.3): two pads of a rigid fork, two contacts on one
link, soft-finger torsion pairs about a common normal on parallel-jaw pads.

The subspace is the null space of the stacked ``[G; T]`` by the library's one rank rule
(:mod:`statics.model.rank`), on dimensionless rows and columns so that it does not
depend on the units: with L the characteristic length of the grasp
(:func:`statics.characteristic_length`), a torsion ``m_z`` is counted as ``m_z / L``
(so every force component is in N), the object torques and the revolute joints'
torques are divided by L. Forces are kept orthogonal to the subspace in those
variables (``C f = 0``), which changes neither the object's equilibrium nor the
joint torques, only what the friction cones may rely on.
"""

from __future__ import annotations

import weakref
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import scipy.linalg.lapack

from statics.analysis.quality import characteristic_length
from statics.model.grasp import Grasp
from statics.model.rank import rank_from_singular_values
from statics.validation import freeze

#: Fraction of a passive direction that one kind of component must carry to name it.
NAMED_FRACTION = 0.5
#: A contact takes part in a passive direction when its share is above this fraction.
INVOLVED_FRACTION = 1e-6

#: The kind of a contact force component, by the row of the wrench it makes ``[f; tau]``.
_KIND = {0: "tangential", 1: "tangential", 2: "normal", 3: "moment", 4: "moment", 5: "torsion"}

_ROTATIONAL: weakref.WeakKeyDictionary[pin.Model, np.ndarray] = weakref.WeakKeyDictionary()


def rotational_coordinates(model: pin.Model) -> np.ndarray:
    """Whether each velocity coordinate turns (its torque is in N m) or slides (its force
    is in N), from the joints' motion subspaces (nv,) bool; computed once per model."""
    found = _ROTATIONAL.get(model)
    if found is None:
        data = model.createData()
        q = pin.neutral(model)
        found = np.zeros(model.nv, dtype=bool)
        for j in range(1, model.njoints):
            J = np.reshape(pin.computeJointJacobian(model, data, q, j), (6, model.nv))
            idx, nv = model.joints[j].idx_v, model.joints[j].nv
            found[idx : idx + nv] = np.linalg.norm(J[3:, idx : idx + nv], axis=0) > 0.0
        freeze(found)
        _ROTATIONAL[model] = found
    return found


@dataclass(frozen=True, eq=False)
class PassiveInternal:
    """The passive internal forces of a grasp on a robot (the module).

    Attributes:
        basis: (m, d) contact forces [N, N m] spanning ``N(G) ∩ N(T)`` (d = 0: none).
        constraint: (d, m): ``constraint @ f = 0`` keeps forces orthogonal to the
            subspace (in the module's dimensionless variables).
        kinds: for each contact force component, ``"normal"``, ``"tangential"`` or
            ``"torsion"`` (m,); contact: the contact of each component (m,).
    """

    basis: np.ndarray
    constraint: np.ndarray
    kinds: tuple[str, ...]
    contact: tuple[int, ...]

    @property
    def dim(self) -> int:
        """d, the number of passive internal forces."""
        return self.basis.shape[1]

    def part(self, f: np.ndarray) -> np.ndarray:
        """The passive part of forces ``f`` (m,): ``f`` minus it is orthogonal to the
        subspace (``constraint @ (f - part) = 0``), with the same equilibrium and joint
        torques (``constraint @ basis`` is the identity)."""
        return self.basis @ (self.constraint @ f)

    def preload(self, f: np.ndarray, kind: str = "normal") -> float:
        """The largest component of ``kind`` (``"normal"`` [N] or ``"torsion"`` [N m]) of
        the passive part of ``f``: the preload that forces ``f`` rely on and no joint sets."""
        part = self.part(f)
        rows = [i for i, k in enumerate(self.kinds) if k == kind]
        return float(np.max(np.abs(part[rows]), initial=0.0))

    def pairs(self) -> list[tuple[int, int]]:
        """The pairs of contacts (i < j) that some passive internal force joins: the block
        (i, j) of the subspace's orthogonal projector is not zero."""
        if not self.dim:
            return []
        scaled, contact = self.constraint.T, np.array(self.contact)
        projector = scaled @ scaled.T
        k = int(contact.max()) + 1
        blocks = np.array(
            [
                [np.abs(projector[np.ix_(contact == i, contact == j)]).max() for j in range(k)]
                for i in range(k)
            ]
        )
        joined = blocks > INVOLVED_FRACTION * blocks.max()
        return [(i, j) for i in range(k) for j in range(i + 1, k) if joined[i, j]]

    def example(self, names: Sequence[str]) -> str:
        """One passive force in words, e.g. ``"the squeeze between left and right"``."""
        scaled = self.constraint.T  # orthonormal columns in the dimensionless variables
        for kind, word in (("normal", "squeeze"), ("torsion", "torsion pair")):
            rows = [i for i, k in enumerate(self.kinds) if k == kind]
            if not rows or not self.dim:
                continue
            _, s, Vt = np.linalg.svd(scaled[rows], full_matrices=False)
            if s[0] ** 2 >= NAMED_FRACTION:
                return f"the {word} {_among(scaled @ Vt[0], self.contact, names)}"
        share = scaled[:, 0] if self.dim else np.zeros(len(self.kinds))
        return f"a shear {_among(share, self.contact, names)}"

    def sentence(self, names: Sequence[str]) -> str:
        """The report's sentence, or "" when the grasp is not hyperstatic."""
        if not self.dim:
            return ""
        count = "1 of the internal forces" if self.dim == 1 else f"{self.dim} internal forces"
        verb = "is" if self.dim == 1 else "are"
        return (
            f"{count}, e.g. {self.example(names)}, {verb} produced by no joint "
            "(a hyperstatic grasp): the budget does not count them."
        )


def _among(direction: np.ndarray, contact: Sequence[int], names: Sequence[str]) -> str:
    """The phrase "between a and b" (or "among a, b and c") of the contacts involved."""
    shares = np.zeros(len(names))
    for value, i in zip(direction, contact):
        shares[i] += value * value
    involved = [names[int(i)] for i in np.flatnonzero(shares > INVOLVED_FRACTION * shares.max())]
    if len(involved) <= 2:
        return "between " + " and ".join(involved)
    return "among " + ", ".join(involved[:-1]) + " and " + involved[-1]


def passive_internal(grasp: Grasp, T: np.ndarray, rotational: np.ndarray) -> PassiveInternal:
    """``N(G) ∩ N(T)`` of ``grasp`` with torque map ``T`` (nv, m); ``rotational`` (nv,):
    :func:`rotational_coordinates` of the robot."""
    L = characteristic_length(grasp)
    kinds, contact = [], []
    for i, c in enumerate(grasp.contacts):
        wrench_rows = np.flatnonzero(c.basis.any(axis=1))  # the wrench row of each component
        kinds += [_KIND[int(row)] for row in wrench_rows]
        contact += [i] * len(wrench_rows)
    D = np.array([L if kind in ("torsion", "moment") else 1.0 for kind in kinds])
    rows = np.r_[np.ones(3), np.full(3, 1.0 / L), np.where(rotational, 1.0 / L, 1.0)]
    M = rows[:, None] * np.vstack([grasp.grasp_map(), T]) * D
    _, s, Vt, info = scipy.linalg.lapack.dgesdd(M, full_matrices=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"SVD did not converge (LAPACK dgesdd info = {info})")
    rank = rank_from_singular_values(s)
    scaled = Vt[rank:]  # (d, m), orthonormal rows
    basis, constraint = (D[:, None] * scaled.T).copy(), scaled / D
    freeze(basis, constraint)
    return PassiveInternal(basis, constraint, tuple(kinds), tuple(contact))
