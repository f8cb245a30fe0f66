"""Torque budgets over many configurations, as arrays: a trajectory, a workspace.

``sweep(robot, Q)`` is :func:`statics.torque_budget` at every row of ``Q``
(N, nq), with the object and its contacts fixed in the hand: the contacts
(``FingerContact.fMc``) are fixed on their finger links, and the object is
fixed in the *hand frame* ``h``, the joint frame closest to the tips that
carries every contact's link (the palm of an arm + hand;
:attr:`ContactFrames.hand_joint`). Its pose at the first configuration,
``wMo``, gives ``hMo = wMh(q_0)^-1 wMo``, and at every q ``wMo(q) = wMh(q) hMo``
(``replace_each=True`` places it afresh at each q instead, with
``robot.place_object(q)``).

The budget's own steps (:mod:`statics.manipulator.budget.steps`) run with the
options validated once: the kinematics at each q, the grasp (``oMc``, the grasp
map and the cones) again only when the finger joints change (the object is fixed
in the hand, so only ``T(q)``, ``g(q)`` and ``w_ext`` change with the arm). The
configurations that share a grasp then go through the other steps together: their
min-norm forces in one :meth:`ContactForceSolver.solve_many` (certified active
sets, the rest by PIQP), and their capacity LPs in batches certified by the
optimal vertices kept so far (:mod:`statics.solvers.vertex`; the others by PIQP,
whose vertices are kept). A certified answer is the unique optimum, the answer
``torque_budget`` gives too. Results are arrays, not N objects; ``result[i]`` is
the :class:`SweepPoint` of configuration i, equal to
``torque_budget(robot, Q[i], result.held(i), result.options)``.

Chunks of ``chunk_size`` configurations run one after another, or on a Dask
cluster (``client``; :mod:`statics.distributed`), whose workers build the
robot from ``recipe``.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from statics.analysis.forces import ForceStatus
from statics.distributed import (
    Recipe,
    check_chunk_size,
    check_client,
    check_recipe,
    chunk_slices,
    map_chunks,
)
from statics.exceptions import InvalidValueError
from statics.manipulator.budget import steps
from statics.manipulator.budget.capacity import capacities, capacity_loads
from statics.manipulator.budget.objectives import ForceProblems, forces
from statics.manipulator.budget.options import BudgetObjective, BudgetOptions
from statics.manipulator.budget.result import (
    BudgetStatus,
    Capacity,
    CapacityStatus,
    friction_use,
)
from statics.manipulator.torques import ContactFrames, velocity_names
from statics.manipulator.wrench_capacity import SlicePart, margin_value
from statics.model.contacts import ContactModel
from statics.model.grasp import Grasp
from statics.solvers.vertex import VertexCache
from statics.types import HeldObject, Robot
from statics.validation import (
    JOINT_LIMIT_TOLERANCE,
    PoseField,
    as_array,
    as_flag,
    as_real_array,
    check_joint_limits,
    check_robot,
    check_sweep_size,
    freeze,
    frozen_dataclass,
    model_fingerprint,
)

#: Configurations per chunk by default. Each chunk starts with empty caches of active sets
#: (its results depend on its configurations alone, on a cluster as here), which take
#: a few hundred configurations to fill.
SWEEP_CHUNK_SIZE = 4096
#: Codes of the ``status`` array: ``BUDGET_STATUSES[code]``.
BUDGET_STATUSES = tuple(BudgetStatus)
#: Codes of the ``capacity_status`` array: ``CAPACITY_STATUSES[code]``.
CAPACITY_STATUSES = tuple(CapacityStatus)
#: Capacity LPs certified together (their data is (N, 2 nv + faces, m + 1)).
CAPACITY_BATCH = 256


@frozen_dataclass(eq=False)
class SweepPoint:
    """The budget at one configuration of a sweep (the fields of :class:`Sweep` at i);
    each field equals the same one of the :class:`TorqueBudget` there.

    Attributes:
        status: :class:`statics.BudgetStatus`.
        utilisation: ``|tau_j| / limit_j`` (nv,).
        most_loaded_joint: the joint with the largest utilisation.
        margin: ``1 - max utilisation`` (the joint headroom).
        capacity: the capacity at q (None when the sweep ran without it).
        friction_utilisation: per contact (k,), against the TRUE mu and gamma, as
            ``TorqueBudget.contacts[j].friction_utilisation``: at most ``1 / S``.
        wMo: the object's world pose (a fresh ``pin.SE3`` on each read).
    """

    status: BudgetStatus
    utilisation: np.ndarray
    most_loaded_joint: str
    margin: float
    capacity: Capacity | None
    friction_utilisation: np.ndarray
    wMo: PoseField = PoseField()


@dataclass(frozen=True, eq=False)
class Sweep:
    """Torque budgets at N configurations; every array is read-only, first axis N.

    Attributes:
        robot: the robot's name; options: the budget options of every configuration.
        joint_names: velocity coordinates (nv,); contact_names: the contacts (k,).
        first_held: the object and contacts at the first configuration.
        hand_joint: the joint whose frame carries the object (``hMo``).
        hMo: the object in that frame (None with ``replace_each``).
        placements: with ``replace_each``, the object and contacts at each
            configuration (N,); else None.
        status: codes (N,) of :data:`BUDGET_STATUSES`.
        utilisation: (N, nv); most_loaded: (N,) indices into ``joint_names``.
        margin: (N,) ``1 - max utilisation``.
        capacity: (N,) [kg, or task-wrench scale]; capacity_status: (N,) codes of
            :data:`CAPACITY_STATUSES`; binding_joints (N, nv) and binding_contacts
            (N, k): what binds it. All four None when the sweep ran without capacity.
        capacity_quantity: ``"mass"`` or ``"task_wrench_scale"``.
        friction_utilisation: (N, k), against the TRUE mu and gamma (at most ``1 / S``).
        hyperstatic: (N,) the number of passive internal forces of each configuration's
            grasp (``TorqueBudget.passive_internal.dim``; 0: not hyperstatic).
        force_margin, torque_margin: (N,) [N], [N m], the wrench capacity's margins
            (``WrenchCapacity.force_margin.value``...; 0.0 where the object is not held,
            NaN where an LP failed); None when the sweep ran without them.
        object_position: (N, 3) [m]; object_rotation: (N, 3, 3), world frame.
    """

    robot: str
    options: BudgetOptions
    joint_names: tuple[str, ...]
    contact_names: tuple[str, ...]
    first_held: HeldObject
    hand_joint: str
    hMo: pin.SE3 | None
    placements: tuple[HeldObject, ...] | None
    status: np.ndarray
    utilisation: np.ndarray
    most_loaded: np.ndarray
    margin: np.ndarray
    capacity: np.ndarray | None
    capacity_status: np.ndarray | None
    binding_joints: np.ndarray | None
    binding_contacts: np.ndarray | None
    capacity_quantity: str
    friction_utilisation: np.ndarray
    hyperstatic: np.ndarray
    force_margin: np.ndarray | None
    torque_margin: np.ndarray | None
    object_position: np.ndarray
    object_rotation: np.ndarray

    def __len__(self) -> int:
        return len(self.status)

    def __getitem__(self, i: int) -> SweepPoint:
        if not -len(self) <= i < len(self):
            raise IndexError(f"configuration {i} of a sweep of {len(self)}")
        return SweepPoint(
            status=BUDGET_STATUSES[self.status[i]],
            utilisation=self.utilisation[i],
            most_loaded_joint=self.joint_names[self.most_loaded[i]],
            margin=float(self.margin[i]),
            capacity=self._capacity(i),
            friction_utilisation=self.friction_utilisation[i],
            wMo=pin.SE3(self.object_rotation[i], self.object_position[i]),
        )

    def _capacity(self, i: int) -> Capacity | None:
        if (
            self.capacity is None  # the four are set together, or none is
            or self.capacity_status is None
            or self.binding_joints is None
            or self.binding_contacts is None
        ):
            return None
        joints, contacts = self.binding_joints[i], self.binding_contacts[i]
        return Capacity(
            CAPACITY_STATUSES[self.capacity_status[i]],
            float(self.capacity[i]),
            self.capacity_quantity,
            tuple(n for n, b in zip(self.joint_names, joints) if b),
            tuple(n for n, b in zip(self.contact_names, contacts) if b),
        )

    def held(self, i: int) -> HeldObject:
        """The object and contacts at configuration i (``torque_budget``'s ``held``)."""
        if self.placements is not None:
            return self.placements[i]
        first = self.first_held
        return HeldObject(self[i].wMo, first.contacts, first.description, first.attached)

    @property
    def ok(self) -> np.ndarray:
        """Whether the robot holds the object at each configuration (N,) bool."""
        return self.status == BUDGET_STATUSES.index(BudgetStatus.OK)

    @property
    def worst(self) -> tuple[int, int]:
        """(configuration, joint) of the largest utilisation."""
        i, j = np.unravel_index(int(np.argmax(self.utilisation)), self.utilisation.shape)
        return int(i), int(j)


@dataclass(frozen=True)
class _Setup:
    """What every chunk needs, the same for all (pickled to the workers): the object at
    the first configuration and its pose in the hand, whether it is placed afresh at
    every q, the effort limits, and the options."""

    held: HeldObject
    hMo: pin.SE3
    replace_each: bool
    capacity: bool
    wrench_margin: bool
    limits: np.ndarray
    options: BudgetOptions


@dataclass(frozen=True)
class _Chunk:
    """The compact arrays of one chunk of configurations (and, with ``replace_each``,
    its placements)."""

    status: np.ndarray
    utilisation: np.ndarray
    most_loaded: np.ndarray
    margin: np.ndarray
    capacity: np.ndarray
    capacity_status: np.ndarray
    binding_joints: np.ndarray
    binding_contacts: np.ndarray
    friction_utilisation: np.ndarray
    hyperstatic: np.ndarray
    force_margin: np.ndarray
    torque_margin: np.ndarray
    object_position: np.ndarray
    object_rotation: np.ndarray
    placements: list[HeldObject]

    @classmethod
    def zeros(cls, n: int, nv: int, k: int) -> _Chunk:
        """Arrays for n configurations of nv velocities and k contacts."""
        return cls(
            status=np.zeros(n, dtype=np.uint8),
            utilisation=np.zeros((n, nv)),
            most_loaded=np.zeros(n, dtype=np.int32),
            margin=np.zeros(n),
            capacity=np.zeros(n),
            capacity_status=np.zeros(n, dtype=np.uint8),
            binding_joints=np.zeros((n, nv), dtype=bool),
            binding_contacts=np.zeros((n, k), dtype=bool),
            friction_utilisation=np.zeros((n, k)),
            hyperstatic=np.zeros(n, dtype=np.uint8),
            force_margin=np.zeros(n),
            torque_margin=np.zeros(n),
            object_position=np.zeros((n, 3)),
            object_rotation=np.zeros((n, 3, 3)),
            placements=[],
        )


#: The arrays of a :class:`_Chunk` (its fields but the placements).
_ARRAYS = tuple(f.name for f in dataclasses.fields(_Chunk) if f.name != "placements")


@dataclass(frozen=True)
class _Segment:
    """Consecutive configurations that share one grasp: from ``start`` on, until the next."""

    start: int
    grasp: Grasp
    design: steps.Design


class _Engine:
    """The budget's steps for one chunk of configurations.

    Each q gets its kinematics; consecutive configurations with the same grasp (the
    fingers still, or the object fixed in the hand) then go through the rest of the
    steps together: one batch of min-norm forces (:meth:`ContactForceSolver.solve_many`)
    and batches of capacity LPs certified by the vertices kept so far
    (:mod:`statics.solvers.vertex`).
    """

    def __init__(self, robot: Robot, setup: _Setup) -> None:
        self.robot, self.setup, self.options = robot, setup, setup.options
        self.problems = ForceProblems()
        self.vertices = VertexCache()
        self.frames = steps.contact_frames(robot.model, setup.held, self.options)
        self.finger_q = finger_coordinates(robot.model, self.frames)
        self.names = [c.name for c in setup.held.contacts]
        self._fingers: np.ndarray | None = None

    def run(self, Q: np.ndarray) -> _Chunk:
        """The arrays of the configurations ``Q`` (n, nq), checked."""
        model = self.robot.model
        n, nv = len(Q), model.nv
        out = _Chunk.zeros(n, nv, len(self.names))
        T, g = np.zeros((n, nv, self.options.model.dim * len(self.names))), np.zeros((n, nv))
        segments: list[_Segment] = []
        for i, q in enumerate(Q):
            kin, wMo, grasp = self._configuration(q, out.placements)
            T[i], g[i] = kin.T, kin.tau_gravity
            out.object_position[i] = wMo.translation
            out.object_rotation[i] = wMo.rotation
            if grasp is not None:
                design = steps.design(grasp, self.options, kin, self.setup.limits, model)
                segments.append(_Segment(i, grasp, design))
        stops = [s.start for s in segments[1:]] + [n]
        for segment, stop in zip(segments, stops):
            self._segment(segment, slice(segment.start, stop), T, g, out)
        return out

    def _configuration(
        self, q: np.ndarray, placements: list[HeldObject]
    ) -> tuple[steps.Kinematics, pin.SE3, Grasp | None]:
        """The kinematics and object pose at q, and a new grasp if q starts one."""
        model, options = self.robot.model, self.options
        if self.setup.replace_each:  # a placement, frames and grasp of its own
            held = steps.check_held(model, self.robot.place_object(q))
            if len(held.contacts) != len(self.names):
                raise InvalidValueError(
                    "replace_each", True, "placements with the same contacts at every q"
                )
            placements.append(held)
            kin = steps.kinematics(model, steps.contact_frames(model, held, options), q)
            return kin, held.wMo, steps.design_grasp(options, held.wMo, self.names, kin.wMcs)
        kin = steps.kinematics(model, self.frames, q)
        wMo = kin.wMh * self.setup.hMo
        fingers = q[self.finger_q]
        if self._fingers is not None and np.array_equal(self._fingers, fingers):
            return kin, wMo, None
        # The object fixed in the hand and the fingers moved: a new grasp.
        self._fingers = fingers.copy()
        return kin, wMo, steps.design_grasp(options, wMo, self.names, kin.wMcs)

    def _segment(
        self, segment: _Segment, s: slice, T: np.ndarray, g: np.ndarray, out: _Chunk
    ) -> None:
        """The forces, torques, statuses and capacities of the configurations ``s``."""
        options, limits = self.options, self.setup.limits
        oRw = np.swapaxes(out.object_rotation[s], 1, 2)
        loads = steps.loads(options, oRw, self.robot.model.gravity.linear)
        T_s, g_s = T[s], g[s]
        F, force_status = self._forces(segment, T_s, g_s, loads.w_ext)
        tau = g_s + (T_s @ F[..., None])[..., 0]
        utilisation = np.abs(tau) / limits
        codes = [BUDGET_STATUSES.index(b) for b in steps.statuses(force_status, tau, limits)]
        out.status[s] = codes
        out.utilisation[s] = utilisation
        out.most_loaded[s] = np.argmax(utilisation, axis=1)
        out.margin[s] = 1.0 - np.max(utilisation, axis=1)
        f = F.reshape(len(F), -1, options.model.dim)
        out.friction_utilisation[s] = friction_use(f, options)[0]
        out.hyperstatic[s] = segment.design.passive.dim
        if self.setup.capacity:
            self._capacities(segment, s, T_s, g_s, loads, oRw, out)
        if self.setup.wrench_margin:
            for j, i in enumerate(range(s.start, s.stop)):
                design = segment.design.at(T_s[j], g_s[j])
                out.force_margin[i], out.torque_margin[i] = (
                    margin_value(design, oRw[j], loads.w_ext[j], part) for part in SlicePart
                )

    def _forces(
        self, segment: _Segment, T_s: np.ndarray, g_s: np.ndarray, W: np.ndarray
    ) -> tuple[np.ndarray, list[ForceStatus]]:
        """The objective's forces (n, m) and their statuses at the configurations of one
        grasp: min-norm ones in one certified batch, the others one by one."""
        grasp, options = segment.grasp, self.options
        if options.objective is BudgetObjective.MIN_NORM:
            solver = self.problems.force_solver(grasp, options, segment.design.C)
            batch = solver.solve_many(W, polish=True)
            return batch.forces, list(batch.status)
        chosen = [
            forces(grasp, segment.design.at(T_j, g_j), w_j, options, self.problems).chosen
            for T_j, g_j, w_j in zip(T_s, g_s, W)
        ]
        return np.array([c.forces for c in chosen]), [c.status for c in chosen]

    def _capacities(
        self,
        segment: _Segment,
        s: slice,
        T_s: np.ndarray,
        g_s: np.ndarray,
        loads: steps.Loads,
        oRw: np.ndarray,
        out: _Chunk,
    ) -> None:
        """The capacities of the configurations ``s``, :data:`CAPACITY_BATCH` at a time."""
        direction, w_fixed, _ = capacity_loads(self.options, loads, oRw)
        for start in range(0, len(T_s), CAPACITY_BATCH):
            part = slice(start, start + CAPACITY_BATCH)
            found = capacities(
                segment.design, T_s[part], g_s[part], direction[part], w_fixed[part], self.vertices
            )
            rows = slice(s.start + start, s.start + start + len(found.value))
            out.capacity[rows] = found.value
            out.capacity_status[rows] = [CAPACITY_STATUSES.index(c) for c in found.status]
            out.binding_joints[rows] = found.binding_joints
            out.binding_contacts[rows] = found.binding_contacts


def finger_coordinates(model: pin.Model, frames: ContactFrames) -> np.ndarray:
    """The configuration coordinates that move a contact in the hand frame (the fingers):
    while they keep their values, so do ``oMc``, the grasp and its cones."""
    hand = set(model.supports[frames.hand_joint])
    joints = sorted(
        {j for fid in frames.frame_ids for j in model.supports[model.frames[fid].parentJoint]}
        - hand
    )
    return np.array(
        [i for j in joints for i in range(model.idx_qs[j], model.idx_qs[j] + model.nqs[j])],
        dtype=int,
    )


def _sweep_chunk(robot: Robot, setup: _Setup, Q: np.ndarray) -> _Chunk:
    """One chunk of a sweep (here, or on a worker that built ``robot`` from the recipe)."""
    return _Engine(robot, setup).run(Q)


def _checked(model: pin.Model, Q: np.ndarray, rows: slice, within_limits: bool) -> np.ndarray:
    """Rows ``rows`` of ``Q`` as a finite float array, each within the joint limits if asked.

    Raises:
        ShapeError, NonFiniteError: a bad chunk (named by its rows).
        InvalidValueError: the first configuration outside the joint position limits.
    """
    Q_rows = as_array(f"Q[{rows.start}:{rows.stop}]", Q[rows], (rows.stop - rows.start, model.nq))
    if within_limits:
        lower, upper = model.lowerPositionLimit, model.upperPositionLimit
        outside = np.any(
            (Q_rows < lower - JOINT_LIMIT_TOLERANCE) | (Q_rows > upper + JOINT_LIMIT_TOLERANCE),
            axis=1,
        )
        if outside.any():
            i = int(np.flatnonzero(outside)[0])
            check_joint_limits(f"Q[{rows.start + i}]", model, Q_rows[i])
    return Q_rows


def _setup(
    robot: Robot,
    q0: np.ndarray,
    held: HeldObject | None,
    options: BudgetOptions,
    replace_each: bool,
    capacity: bool,
    wrench_margin: bool,
) -> _Setup:
    """The first configuration's inputs, object and hand pose, checked once here."""
    inputs = steps.check_inputs(robot, q0, held, options)
    first = steps.place(robot, inputs)
    kin = steps.kinematics(robot.model, steps.contact_frames(robot.model, first, options), q0)
    hMo = kin.wMh.actInv(first.wMo)
    if first.attached and options.model is not ContactModel.RIGID:
        raise InvalidValueError(
            "model", options.model.value, "'rigid' for an object bolted to the robot"
        )
    return _Setup(first, hMo, replace_each, capacity, wrench_margin, inputs.limits, options)


def _checked_recipe(robot: Robot, client: Any, recipe: object) -> Recipe | None:
    """The recipe, checked, whose result each worker checks to be ``robot`` (its model's
    fingerprint); with a client, a recipe is needed and the client checked."""
    if client is not None and recipe is None:
        raise InvalidValueError(
            "recipe",
            recipe,
            "a picklable callable that builds the robot on each worker, "
            "e.g. functools.partial(robots.load, name), when a client is given",
        )
    if client is not None:
        check_client(client)
    if recipe is None:
        return None
    same_robot = functools.partial(check_robot, fingerprint=model_fingerprint(robot.model))
    return check_recipe(recipe, same_robot)


def _checked_chunks(robot: Robot, setup: _Setup, Q: np.ndarray, chunk_size: int) -> list[slice]:
    """The chunks of ``Q``, after refusing a sweep too large for the memory, then any bad
    configuration (the first, chunk by chunk: a memory-mapped ``Q`` is read a chunk at a
    time), before any work."""
    model = robot.model
    contacts, dim = len(setup.held.contacts), setup.options.model.dim
    sizes = (model.nq, model.nv, contacts, dim, chunk_size, setup.replace_each)
    check_sweep_size("Q", len(Q), *sizes)
    slices = chunk_slices(len(Q), chunk_size)
    for rows in slices:
        _checked(model, Q, rows, not setup.options.allow_outside_limits)
    return slices


def sweep(
    robot: Robot,
    Q: npt.ArrayLike,
    held: HeldObject | None = None,
    options: BudgetOptions | None = None,
    *,
    replace_each: bool = False,
    capacity: bool = True,
    wrench_margin: bool = False,
    chunk_size: int = SWEEP_CHUNK_SIZE,
    progress: bool = False,
    client: Any = None,
    recipe: Callable[[], Robot] | None = None,
    **overrides: Any,
) -> Sweep:
    """:func:`statics.torque_budget` at every configuration of ``Q``, as arrays.

    Every argument is checked before any work (the configurations too, a chunk at a
    time), and the memory the sweep needs is bounded
    (:func:`statics.validation.check_sweep_size`).

    Args:
        robot: the assembly (``robots.load(name)``).
        Q: configurations (N, nq) of real numbers; a memory-mapped array is read one
            chunk at a time.
        held: the object and contacts at ``Q[0]``; default ``robot.place_object(Q[0])``.
            They then move with the hand (module docstring).
        options: the budget options of every configuration (:class:`BudgetOptions`).
        replace_each: place the object afresh at every q (``robot.place_object(q)``).
        capacity: also compute the capacity at every q (one more LP per q).
        wrench_margin: also the force and torque margins of the wrench capacity at every
            q (:func:`statics.wrench_capacity`: a search of some 20 LPs each).
        chunk_size: configurations per chunk (per task on a cluster).
        progress: a progress bar on stderr.
        client: a running ``dask.distributed.Client``: the chunks run on its workers.
        recipe: with ``client``, a picklable callable with no arguments that builds
            ``robot`` on each worker, e.g. ``functools.partial(robots.load,
            "ur5_allegro")`` or a function of your script; each worker checks that it
            built a robot with ``robot``'s model.
        overrides: options changed from ``options``, by name (``object_mass``, ``mu``...).

    Raises:
        InvalidValueError: a flag that is not True or False, no robot, an empty ``Q`` or
            one of strings, complex numbers or booleans, ``client`` not a running Dask
            client or without ``recipe``, a recipe that is not a picklable callable
            (:func:`statics.distributed.check_recipe`), a configuration outside the
            joint limits; on a worker, a recipe that built something else.
        ResourceLimitError: more configurations than the memory limit allows.
        UnknownNameError: an override that is not a budget option.
        ShapeError, NonFiniteError: a bad configuration (its chunk is named).
    """
    options = BudgetOptions.of(options, **overrides)
    replace_each, capacity = as_flag("replace_each", replace_each), as_flag("capacity", capacity)
    wrench_margin = as_flag("wrench_margin", wrench_margin)
    progress, size = as_flag("progress", progress), check_chunk_size(chunk_size)
    nq = check_robot("robot", robot).nq
    Q = as_real_array("Q", Q, (None, nq))  # an ndarray (a memmap) is not read here
    if len(Q) == 0:
        raise InvalidValueError("Q", Q.shape, f"at least one configuration (N >= 1, {nq})")
    checked_recipe = _checked_recipe(robot, client, recipe)
    q0 = as_array("Q[0]", Q[0], (nq,))
    setup = _setup(robot, q0, held, options, replace_each, capacity, wrench_margin)
    slices = _checked_chunks(robot, setup, Q, size)
    within_limits = not options.allow_outside_limits
    chunks = ((setup, _checked(robot.model, Q, s, within_limits)) for s in slices)
    results = map_chunks(
        _sweep_chunk,
        chunks,
        local=robot,
        recipe=checked_recipe,
        client=client,
        sizes=[s.stop - s.start for s in slices],
        progress=progress,
    )
    return _gathered(robot, setup, slices, results)


def _gathered(robot: Robot, setup: _Setup, slices: list[slice], chunks: Any) -> Sweep:
    """The :class:`Sweep` of the chunks' arrays, in order."""
    model, n = robot.model, slices[-1].stop
    out = _Chunk.zeros(n, model.nv, len(setup.held.contacts))
    for s, chunk in zip(slices, chunks):
        for name in _ARRAYS:
            getattr(out, name)[s] = getattr(chunk, name)
        out.placements.extend(chunk.placements)
    freeze(*(getattr(out, name) for name in _ARRAYS))
    capacity = setup.capacity
    return Sweep(
        robot=robot.name,
        options=setup.options,
        joint_names=velocity_names(model),
        contact_names=tuple(c.name for c in setup.held.contacts),
        first_held=setup.held,
        hand_joint=model.names[steps.contact_frames(model, setup.held, setup.options).hand_joint],
        hMo=None if setup.replace_each else setup.hMo,
        placements=tuple(out.placements) if setup.replace_each else None,
        status=out.status,
        utilisation=out.utilisation,
        most_loaded=out.most_loaded,
        margin=out.margin,
        capacity=out.capacity if capacity else None,
        capacity_status=out.capacity_status if capacity else None,
        binding_joints=out.binding_joints if capacity else None,
        binding_contacts=out.binding_contacts if capacity else None,
        capacity_quantity=(
            "mass" if setup.options.capacity_direction is None else "task_wrench_scale"
        ),
        friction_utilisation=out.friction_utilisation,
        hyperstatic=out.hyperstatic,
        force_margin=out.force_margin if setup.wrench_margin else None,
        torque_margin=out.torque_margin if setup.wrench_margin else None,
        object_position=out.object_position,
        object_rotation=out.object_rotation,
    )
