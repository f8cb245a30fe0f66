"""The exact-cone budget as a Pinocchio + cvxpy script (Clarabel), rebuilt per
configuration: what a user would write for second-order friction cones.

Kinematics from Pinocchio (LOCAL Jacobians of the finger frames moved to the contact
frames, the grasp map from the contact poses in the object frame, ``g(q)``); soft
fingers ``|(f_x, f_y)| <= (mu / S) f_z`` and ``|m_z| <= (gamma / S) f_z``; the min-norm
forces (``min |f|^2`` s.t. ``G f = -w``) and the capacity (``max y`` s.t. ``G f + y d =
0``, ``|g + T f| <= limits``, ``y >= 0``), both solved by Clarabel at the library's
tolerance (:data:`.script.CLARABEL_SETTINGS`).
"""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import pinocchio as pin

from benchmarks.peers.script import BASIS, CLARABEL_SETTINGS
from statics import BudgetOptions, HeldObject


def exact_budget(
    model: pin.Model,
    data: pin.Data,
    limits: np.ndarray,
    q: np.ndarray,
    held: HeldObject,
    options: BudgetOptions,
) -> tuple[np.ndarray, float]:
    """The min-norm forces (m,) and the capacity [kg] at ``q``."""
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    G, T = [], []
    for c in held.contacts:
        wMc = data.oMf[c.frame_id] * c.fMc
        G.append(held.wMo.actInv(wMc).toDualActionMatrix()[:, BASIS])
        J = c.fMc.inverse().toActionMatrix() @ pin.getFrameJacobian(
            model, data, c.frame_id, pin.LOCAL
        )
        T.append(J.T[:, BASIS])
    G_, T_ = np.hstack(G), np.hstack(T)
    g = pin.computeGeneralizedGravity(model, data, q)
    S = options.safety_factor
    mu, gamma = options.mu / S, options.gamma / S
    per_kg = np.r_[held.wMo.rotation.T @ model.gravity.linear, np.zeros(3)]
    f, y = cp.Variable(G_.shape[1]), cp.Variable()
    cones = []
    for i in range(len(held.contacts)):
        fx, fy, fz, mz = f[4 * i], f[4 * i + 1], f[4 * i + 2], f[4 * i + 3]
        cones += [cp.norm(cp.hstack([fx, fy])) <= mu * fz, cp.abs(mz) <= gamma * fz]
    forces = cp.Problem(
        cp.Minimize(cp.sum_squares(f)), [G_ @ f == -options.object_mass * per_kg, *cones]
    )
    forces.solve(solver="CLARABEL", **CLARABEL_SETTINGS)
    found = np.array(f.value)
    capacity = cp.Problem(
        cp.Maximize(y), [G_ @ f + y * per_kg == 0, y >= 0, cp.abs(g + T_ @ f) <= limits, *cones]
    )
    capacity.solve(solver="CLARABEL", **CLARABEL_SETTINGS)
    return found, float(np.asarray(y.value))
