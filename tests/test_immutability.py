"""Immutable values: results copy what they are given and hand out read-only arrays and
fresh poses, so that mutating any input (or anything read back) after a call changes
nothing computed."""

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

import statics
from statics import Contact, FingerContact, Grasp, HeldObject
from statics.analysis.forces import ContactForces, ContactForceSolver, contact_forces
from statics.manipulator.budget import torque_budget
from statics.model.grasp import box_grasp


def snapshot(b):
    """Every number of a budget, copied."""
    return {
        "q": b.q.copy(),
        "tau": b.tau.copy(),
        "limits": b.limits.copy(),
        "w_ext": b.w_ext.copy(),
        "task_wrench": b.options.task_wrench.copy(),
        "capacity_direction": b.options.capacity_direction.copy(),
        "forces": b.forces.forces.copy(),
        "wMo": b.held.wMo.homogeneous.copy(),
        "fMc": [c.fMc.homogeneous.copy() for c in b.held.contacts],
        "wMc": [c.wMc.homogeneous.copy() for c in b.contacts],
        "contact_forces": [c.force.copy() for c in b.contacts],
        "oMc": [c.oMc.homogeneous.copy() for c in b.forces.grasp.contacts],
    }


def assert_same(before, after):
    for key, value in before.items():
        np.testing.assert_array_equal(np.asarray(after[key]), np.asarray(value), err_msg=key)


def test_mutating_every_budget_input_after_the_call_changes_nothing(assemblies):
    asm = assemblies["allegro"]
    placed = asm.place_object(asm.q_grasp)
    wMo = placed.wMo
    fMcs = [c.fMc for c in placed.contacts]
    held = HeldObject(
        wMo,
        tuple(FingerContact(c.frame, c.frame_id, M, c.name) for c, M in zip(placed.contacts, fMcs)),
        placed.description,
    )
    q = np.array(asm.q_grasp)
    task = np.array([0.0, 0.0, -0.5, 0.0, 0.01, 0.0])
    limits = np.array(asm.effort_limits) * 2.0
    direction = np.array([1.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    b = torque_budget(
        asm, q, held, task_wrench=task, effort_limits=limits, capacity_direction=direction
    )
    before, document = snapshot(b), b.to_dict()

    q += 0.3
    task[:] = 100.0
    limits[:] = 1e-3
    direction[:] = -7.0
    wMo.translation = np.array([9.0, 9.0, 9.0])
    wMo.rotation = np.diag([1.0, -1.0, -1.0])
    for M in fMcs:
        M.translation = np.array([1.0, 2.0, 3.0])
    assert_same(before, snapshot(b))

    # What is read back cannot be changed either.
    for array in (
        b.q,
        b.tau,
        b.limits,
        b.w_ext,
        b.options.task_wrench,
        b.options.capacity_direction,
    ):
        with pytest.raises(ValueError):
            array[0] = 42.0
    with pytest.raises(ValueError):
        b.contact_poses[0, 0, 3] = 42.0
    with pytest.raises(ValueError):
        b.forces.forces[0] = 42.0
    with pytest.raises(ValueError):
        b.contacts[0].force[0] = 42.0
    b.held.wMo.translation[:] = 5.0
    b.contacts[0].wMc.translation[:] = 5.0
    b.held.contacts[0].fMc.translation[:] = 5.0
    b.forces.grasp.contacts[0].oMc.translation[:] = 5.0
    with pytest.raises(TypeError):
        b.timings["total"] = 0.0
    assert_same(before, snapshot(b))
    after = b.to_dict()
    document.pop("timings_s"), after.pop("timings_s")
    assert after == document


def test_the_check_sees_a_change_when_there_is_one(assemblies):
    """The snapshot comparison fails on budgets whose numbers differ."""
    asm = assemblies["allegro"]
    push = [1.0, 0, 0, 0, 0, 0]
    one = torque_budget(asm, asm.q_grasp, capacity_direction=push)
    other = torque_budget(asm, asm.q_grasp, object_mass=0.5, capacity_direction=push)
    with pytest.raises(AssertionError, match="tau"):
        assert_same(snapshot(one), snapshot(other))


def test_contact_forces_copy_the_wrench():
    grasp = box_grasp(mu=0.5)
    w = np.array([0.0, 0.0, -4.9, 0.0, 0.0, 0.0])
    result = contact_forces(grasp, w)
    forces, residual = result.forces.copy(), result.residual_wrench.copy()
    w[:] = 100.0
    np.testing.assert_array_equal(result.w_ext, [0.0, 0.0, -4.9, 0.0, 0.0, 0.0])
    np.testing.assert_array_equal(result.forces, forces)
    np.testing.assert_array_equal(result.residual_wrench, residual)
    for array in (result.forces, result.w_ext, result.residual_wrench, result.contact_forces[0]):
        with pytest.raises(ValueError):
            array[0] = 1.0


def test_a_contact_pose_read_back_cannot_change_the_contact_or_its_grasp_block():
    oMc = pin.SE3(np.eye(3), np.array([0.0, -0.05, 0.0]))
    c = Contact(oMc, "soft", 0.5, 0.01, "tip")
    block, G = c.grasp_block.copy(), Grasp([c]).grasp_map().copy()
    c.oMc.translation[:] = [1.0, 2.0, 3.0]
    read = c.oMc
    read.translation = np.array([1.0, 2.0, 3.0])
    oMc.translation = np.array([4.0, 5.0, 6.0])  # the pose it was built from
    np.testing.assert_array_equal(c.oMc.translation, [0.0, -0.05, 0.0])
    np.testing.assert_array_equal(c.grasp_block, block)
    np.testing.assert_array_equal(Grasp([c]).grasp_map(), G)
    np.testing.assert_allclose(c.grasp_block, c.oMc.toDualActionMatrix() @ c.model.basis)


def test_solver_solutions_are_read_only():
    solution = statics.solvers.highs_lp(np.ones(2), bounds=(0.0, 1.0))
    for array in (solution.x, solution.y, solution.z):
        with pytest.raises(ValueError):
            array[...] = 1.0


def test_results_are_frozen_and_own_their_arrays():
    """A solve's ContactForces and the solver's Solution are frozen, their arrays read-only
    and not shared with the caller's wrench."""
    solver = ContactForceSolver(box_grasp(mu=0.5))
    w = np.array([0.0, 0.0, -4.9, 0.0, 0.0, 0.0])
    result = solver.solve(w)
    assert w.flags.writeable and not np.shares_memory(result.w_ext, w)
    fields = {f.name: getattr(result, f.name) for f in dataclasses.fields(ContactForces)}
    again = ContactForces(**fields)
    for name, value in fields.items():
        np.testing.assert_array_equal(getattr(again, name), value)
    solution = statics.solvers.highs_lp(np.ones(2), bounds=(0.0, 1.0))
    for frozen in (result, solution):
        with pytest.raises(dataclasses.FrozenInstanceError):
            frozen.status = None
    for array in (result.forces, result.w_ext, result.residual_wrench, solution.z):
        with pytest.raises(ValueError):
            array[0] = 1.0


def test_a_re_solve_leaves_earlier_results_as_they_were():
    """Results own their arrays: neither the next solve (PIQP overwrites its workspace)
    nor the next wrench changes what an earlier solve returned."""
    solver = ContactForceSolver(box_grasp(mu=0.5))
    first = solver.solve(np.array([0.0, 0.0, -4.9, 0.0, 0.0, 0.0]))
    before = {n: getattr(first, n).copy() for n in ("forces", "w_ext", "residual_wrench")}
    second = solver.solve(np.array([1.0, 0.5, -9.0, 0.0, 0.01, 0.0]))
    assert not np.allclose(second.forces, first.forces)
    for name, value in before.items():
        np.testing.assert_array_equal(getattr(first, name), value)
        assert not np.shares_memory(getattr(first, name), getattr(second, name))
