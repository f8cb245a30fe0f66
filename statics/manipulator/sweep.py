"""Torque budgets over many configurations, as arrays: a trajectory, a workspace.

``sweep(robot, Q)`` is :func:`statics.torque_budget` at every row of ``Q``
(N, nq), with the object and its contacts fixed in the hand: the contacts
(``FingerContact.fMc``) are fixed on their finger links, and the object is
fixed in the *hand frame* ``a``, the joint frame closest to the tips that
carries every contact's link (the palm of an arm + hand). Its pose at the
first configuration, ``wMo``, gives ``aMo = wMa(q_0)^-1 wMo``, and at every q
``wMo(q) = wMa(q) aMo`` (``replace_each=True`` places it afresh at each q
instead, with ``robot.place_object(q)``).

The budget's own steps (:mod:`statics.manipulator.budget`) run with the
inputs validated once and one ``pin.Data``: the kinematics at each q, the
grasp (``oMc``, the grasp map and the cones) again only when the finger
joints change (the object is fixed in the hand, so only ``T(q)``, ``g(q)``
and ``w_ext`` change with the arm). The configurations that share a grasp
then go through the other steps together: their min-norm forces in one
:meth:`ContactForceSolver.solve_many` (certified active sets, the rest by
PIQP), and their capacity LPs in batches certified by the optimal vertices
kept so far (:mod:`statics.solvers.vertex`; the others by PIQP, whose
vertices are kept). A certified answer is the unique optimum, the answer
``torque_budget`` gives too. Results are arrays, not N objects;
``result[i]`` is the :class:`SweepPoint` of configuration i, equal to
``torque_budget(robot, Q[i], result.held(i))``.

Chunks of ``chunk_size`` configurations run one after another, or on a Dask
cluster (``client``; :mod:`statics.distributed`), whose workers build the
robot from ``recipe``.
"""

from __future__ import annotations

import dataclasses
import inspect
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from statics.distributed import chunk_slices, map_chunks
from statics.exceptions import InvalidValueError, UnknownNameError
from statics.manipulator.budget import (
    BudgetObjective,
    BudgetStatus,
    Capacity,
    CapacityStatus,
    _capacities,
    _capacity_loads,
    _contact_frames,
    _Design,
    _design,
    _external_wrench,
    _forces,
    _grasp,
    _Inputs,
    _inputs,
    _Kinematics,
    _kinematics,
    _Problems,
    _statuses,
    torque_budget,
    velocity_names,
)
from statics.model.cones import friction_utilisation
from statics.model.grasp import Grasp
from statics.scratch import thread_data
from statics.solvers.vertex import VertexCache
from statics.types import HeldObject, Robot
from statics.validation import (
    JOINT_LIMIT_TOLERANCE,
    PoseField,
    as_array,
    check_joint_limits,
    frozen_dataclass,
    read_only,
)

#: Configurations per chunk by default. Each chunk starts with empty caches of active sets
#: (its results depend on its configurations alone, on a cluster as here), which take
#: a few hundred configurations to fill.
SWEEP_CHUNK_SIZE = 4096
#: Codes of the ``status`` array: ``BUDGET_STATUSES[code]``.
BUDGET_STATUSES = tuple(BudgetStatus)
#: Codes of the ``capacity_status`` array: ``CAPACITY_STATUSES[code]``.
CAPACITY_STATUSES = tuple(CapacityStatus)


def budget_options(options: Mapping[str, Any]) -> dict[str, Any]:
    """:func:`torque_budget`'s keyword options: those given, its defaults for the rest.

    Raises:
        UnknownNameError: a name that is not one of its keyword options.
    """
    defaults = {
        name: p.default
        for name, p in inspect.signature(torque_budget).parameters.items()
        if p.kind is inspect.Parameter.KEYWORD_ONLY
    }
    for name in options:
        if name not in defaults:
            raise UnknownNameError("torque_budget option", name, defaults)
    return defaults | dict(options)


def hand_joint(model: pin.Model, frame_ids: Sequence[int]) -> int:
    """The deepest joint that supports every frame of ``frame_ids`` (the hand frame)."""
    chains = [list(model.supports[model.frames[fid].parentJoint]) for fid in frame_ids]
    common = 0
    for joints in zip(*chains):
        if len(set(joints)) > 1:
            break
        common = joints[0]
    return int(common)


@frozen_dataclass(eq=False)
class SweepPoint:
    """The budget at one configuration of a sweep (the fields of :class:`Sweep` at i).

    Attributes:
        status: :class:`statics.BudgetStatus`.
        utilisation: ``|tau_j| / limit_j`` (nv,).
        most_loaded_joint: the joint with the largest utilisation.
        margin: ``1 - max utilisation`` (the joint headroom).
        capacity: the capacity at q (None when the sweep ran without it).
        friction_utilisation: per contact (k,); 1 = slipping.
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
        robot: the robot's name.
        joint_names: velocity coordinates (nv,); contact_names: the contacts (k,).
        first_held: the object and contacts at the first configuration.
        hand_joint: the joint whose frame carries the object (``aMo``).
        aMo: the object in that frame (None with ``replace_each``).
        status: codes (N,) of :data:`BUDGET_STATUSES`.
        utilisation: (N, nv); most_loaded: (N,) indices into ``joint_names``.
        margin: (N,) ``1 - max utilisation``.
        capacity: (N,) [kg, or task-wrench scale]; capacity_status: (N,) codes of
            :data:`CAPACITY_STATUSES`; binding_joints (N, nv) and binding_contacts
            (N, k): what binds it. All four None when the sweep ran without capacity.
        capacity_quantity: ``"mass"`` or ``"task_wrench_scale"``.
        friction_utilisation: (N, k).
        object_position: (N, 3) [m]; object_rotation: (N, 3, 3), world frame.
    """

    robot: str
    joint_names: tuple[str, ...]
    contact_names: tuple[str, ...]
    first_held: HeldObject
    hand_joint: str
    aMo: pin.SE3 | None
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
    object_position: np.ndarray
    object_rotation: np.ndarray

    def __len__(self) -> int:
        return len(self.status)

    def __getitem__(self, i: int) -> SweepPoint:
        if not -len(self) <= i < len(self):
            raise IndexError(f"configuration {i} of a sweep of {len(self)}")
        capacity = None
        if (
            self.capacity is not None  # the four are set together, or none is
            and self.capacity_status is not None
            and self.binding_joints is not None
            and self.binding_contacts is not None
        ):
            binding = self.binding_joints[i], self.binding_contacts[i]
            capacity = Capacity(
                CAPACITY_STATUSES[self.capacity_status[i]],
                float(self.capacity[i]),
                self.capacity_quantity,
                tuple(n for n, b in zip(self.joint_names, binding[0]) if b),
                tuple(n for n, b in zip(self.contact_names, binding[1]) if b),
            )
        return SweepPoint(
            status=BUDGET_STATUSES[self.status[i]],
            utilisation=self.utilisation[i],
            most_loaded_joint=self.joint_names[self.most_loaded[i]],
            margin=float(self.margin[i]),
            capacity=capacity,
            friction_utilisation=self.friction_utilisation[i],
            wMo=pin.SE3(self.object_rotation[i], self.object_position[i]),
        )

    def held(self, i: int) -> HeldObject:
        """The object and contacts at configuration i (``torque_budget``'s ``held``)."""
        return HeldObject(self[i].wMo, self.first_held.contacts, self.first_held.description)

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
    """What every chunk needs, the same for all (pickled to the workers)."""

    q0: np.ndarray
    held: HeldObject | None
    replace_each: bool
    capacity: bool
    options: Mapping[str, Any]


@dataclass(frozen=True)
class _Chunk:
    """The compact arrays of one chunk of configurations."""

    status: np.ndarray
    utilisation: np.ndarray
    most_loaded: np.ndarray
    margin: np.ndarray
    capacity: np.ndarray
    capacity_status: np.ndarray
    binding_joints: np.ndarray
    binding_contacts: np.ndarray
    forces: np.ndarray
    object_position: np.ndarray
    object_rotation: np.ndarray

    @classmethod
    def zeros(cls, n: int, nv: int, k: int, m: int) -> _Chunk:
        """Arrays for n configurations of nv velocities, k contacts and m force components."""
        return cls(
            status=np.zeros(n, dtype=np.uint8),
            utilisation=np.zeros((n, nv)),
            most_loaded=np.zeros(n, dtype=np.int32),
            margin=np.zeros(n),
            capacity=np.zeros(n),
            capacity_status=np.zeros(n, dtype=np.uint8),
            binding_joints=np.zeros((n, nv), dtype=bool),
            binding_contacts=np.zeros((n, k), dtype=bool),
            forces=np.zeros((n, m)),
            object_position=np.zeros((n, 3)),
            object_rotation=np.zeros((n, 3, 3)),
        )


#: Capacity LPs certified together (their data is (N, 2 nv + faces, m + 1)).
CAPACITY_BATCH = 256


@dataclass(frozen=True)
class _Segment:
    """Consecutive configurations that share one grasp: from ``start`` on, until the next."""

    start: int
    grasp: Grasp
    design: _Design
    inputs: _Inputs


class _Engine:
    """The budget's steps for one chunk, set up at the first configuration.

    Each q gets its kinematics; consecutive configurations with the same grasp (the
    fingers still, or the object fixed in the hand) then go through the rest of the
    steps together: one batch of min-norm forces (:meth:`ContactForceSolver.solve_many`)
    and batches of capacity LPs certified by the vertices kept so far
    (:mod:`statics.solvers.vertex`).
    """

    def __init__(self, robot: Robot, setup: _Setup) -> None:
        self.robot, self.setup = robot, setup
        model = robot.model
        self.inputs: _Inputs = _inputs(robot, setup.q0, setup.held, **setup.options)
        self.joint_names = velocity_names(model)
        contacts = self.inputs.held.contacts
        frame_ids = [c.frame_id for c in contacts]
        self.anchor = hand_joint(model, frame_ids)
        self.frames = _contact_frames(self.inputs)
        kin = _kinematics(model, self.frames, self.inputs.q)
        wMo = self.inputs.held.wMo
        self.aMo = thread_data(model).oMi[self.anchor].actInv(wMo)
        self.grasp0 = _grasp(self.inputs, wMo, kin.wMcs)
        self.gravity = model.gravity.linear.copy()
        self.problems = _Problems()
        self.vertices = VertexCache()
        # The coordinates that move a contact in the hand frame (the fingers): while they
        # keep their values, so do oMc, the grasp and its cones.
        anchor_joints = set(model.supports[self.anchor])
        finger_joints = sorted(
            {j for fid in frame_ids for j in model.supports[model.frames[fid].parentJoint]}
            - anchor_joints
        )
        self.finger_q = np.array(
            [
                i
                for j in finger_joints
                for i in range(model.idx_qs[j], model.idx_qs[j] + model.nqs[j])
            ],
            dtype=int,
        )
        self._fingers: np.ndarray | None = None

    def run(self, Q: np.ndarray) -> _Chunk:
        n, nv, k = len(Q), self.robot.model.nv, len(self.inputs.held.contacts)
        m = self.grasp0.dim
        out = _Chunk.zeros(n, nv, k, m)
        T, g = np.zeros((n, nv, m)), np.zeros((n, nv))
        segments: list[_Segment] = []
        for i, q in enumerate(Q):
            kin, wMo, segment = self._configuration(i, q)
            T[i], g[i] = kin.T, kin.tau_gravity
            out.object_position[i] = wMo.translation
            out.object_rotation[i] = wMo.rotation
            if segment is not None:
                segments.append(segment)
        stops = [s.start for s in segments[1:]] + [n]
        for segment, stop in zip(segments, stops):
            self._segment(segment, slice(segment.start, stop), T, g, out)
        return out

    def _configuration(self, i: int, q: np.ndarray) -> tuple[_Kinematics, pin.SE3, _Segment | None]:
        """The kinematics and object pose at q, and a new segment if q starts one."""
        model, inputs = self.robot.model, self.inputs
        if self.setup.replace_each:
            held = self.robot.place_object(q)
            inputs = dataclasses.replace(inputs, q=q, held=held)
            kin = _kinematics(model, _contact_frames(inputs), q)  # its own contacts
            grasp = _grasp(inputs, held.wMo, kin.wMcs)
            return kin, held.wMo, _Segment(i, grasp, _design(grasp, inputs, kin), inputs)
        fingers = q[self.finger_q]
        same = self._fingers is not None and np.array_equal(self._fingers, fingers)
        kin = _kinematics(model, self.frames, q, poses=not same)
        wMo = thread_data(model).oMi[self.anchor] * self.aMo  # the data kin just wrote
        if same:
            return kin, wMo, None
        # The object fixed in the hand and the fingers moved: a new grasp.
        self._fingers = fingers.copy()
        grasp = _grasp(inputs, wMo, kin.wMcs)
        return kin, wMo, _Segment(i, grasp, _design(grasp, inputs, kin), inputs)

    def _segment(
        self, segment: _Segment, s: slice, T: np.ndarray, g: np.ndarray, out: _Chunk
    ) -> None:
        """The forces, torques, statuses and capacities of the configurations ``s``."""
        grasp, design, inputs = segment.grasp, segment.design, segment.inputs
        oRw = np.swapaxes(out.object_rotation[s], 1, 2)
        loads = _external_wrench(inputs, oRw, self.gravity)
        T_s, g_s = T[s], g[s]
        if inputs.objective is BudgetObjective.MIN_NORM:
            batch = self.problems.force_solver(grasp, inputs).solve_many(loads.w_ext, polish=True)
            F, force_status = batch.forces, list(batch.status)
        else:
            chosen = [
                _forces(
                    grasp,
                    dataclasses.replace(design, T=T_j, g=g_j),
                    w_j,
                    inputs,
                    self.problems,
                ).chosen
                for T_j, g_j, w_j in zip(T_s, g_s, loads.w_ext)
            ]
            F, force_status = np.array([c.forces for c in chosen]), [c.status for c in chosen]
        tau = g_s + (T_s @ F[..., None])[..., 0]
        utilisation = np.abs(tau) / inputs.limits
        out.status[s] = [
            BUDGET_STATUSES.index(b) for b in _statuses(force_status, tau, inputs.limits)
        ]
        out.utilisation[s] = utilisation
        out.most_loaded[s] = np.argmax(utilisation, axis=1)
        out.margin[s] = 1.0 - np.max(utilisation, axis=1)
        out.forces[s] = F
        if not self.setup.capacity:
            return
        direction, w_fixed, _ = _capacity_loads(inputs, loads, oRw)
        for start in range(0, len(T_s), CAPACITY_BATCH):
            part = slice(start, start + CAPACITY_BATCH)
            found = _capacities(
                design, T_s[part], g_s[part], direction[part], w_fixed[part], self.vertices
            )
            rows = slice(s.start + start, s.start + start + len(found.value))
            out.capacity[rows] = found.value
            out.capacity_status[rows] = [CAPACITY_STATUSES.index(c) for c in found.status]
            out.binding_joints[rows] = found.binding_joints
            out.binding_contacts[rows] = found.binding_contacts


def _frozen(array: np.ndarray) -> np.ndarray:
    """``array`` itself, made read-only (no copy: the sweep's arrays are not shared)."""
    array.flags.writeable = False
    return array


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


def sweep(
    robot: Robot,
    Q: npt.ArrayLike,
    held: HeldObject | None = None,
    *,
    replace_each: bool = False,
    capacity: bool = True,
    chunk_size: int = SWEEP_CHUNK_SIZE,
    progress: bool = False,
    client: Any = None,
    recipe: Callable[[], Robot] | None = None,
    **options: Any,
) -> Sweep:
    """:func:`statics.torque_budget` at every configuration of ``Q``, as arrays.

    Args:
        robot: the assembly (``robots.load(name)``).
        Q: configurations (N, nq); a memory-mapped array is read one chunk at a time.
        held: the object and contacts at ``Q[0]``; default ``robot.place_object(Q[0])``.
            They then move with the hand (module docstring).
        replace_each: place the object afresh at every q (``robot.place_object(q)``).
        capacity: also compute the capacity at every q (one more LP per q).
        chunk_size: configurations per chunk (per task on a cluster).
        progress: a progress bar on stderr.
        client: a ``dask.distributed.Client``: the chunks run on its workers.
        recipe: with ``client``, a picklable callable that builds ``robot`` on each
            worker, e.g. ``functools.partial(robots.load, "ur5_allegro")``.
        options: :func:`statics.torque_budget`'s keyword options (``object_mass``,
            ``mu``, ``torque_aware``...), validated once.

    Raises:
        InvalidValueError: ``client`` without ``recipe``, or an empty ``Q``.
        UnknownNameError: an option that :func:`torque_budget` does not take.
        ShapeError, NonFiniteError: a bad configuration (its chunk is named).
    """
    nq = robot.model.nq
    Q = Q if isinstance(Q, np.ndarray) else np.asarray(Q, dtype=float)  # a memmap stays one
    if np.ndim(Q) != 2 or np.shape(Q)[1] != nq or np.shape(Q)[0] == 0:
        as_array("Q", Q, (None, nq))  # a ShapeError for the wrong shape
        raise InvalidValueError("Q", np.shape(Q), f"at least one configuration (N >= 1, {nq})")
    if client is not None and recipe is None:
        raise InvalidValueError(
            "recipe",
            recipe,
            "a picklable callable that builds the robot on each worker, "
            "e.g. functools.partial(robots.load, name), when a client is given",
        )
    n = len(Q)
    q0 = read_only(as_array("Q[0]", Q[0], (nq,)))
    options = budget_options(options)
    held = robot.place_object(q0) if held is None and not replace_each else held
    setup = _Setup(q0, held, replace_each, capacity, options)
    first = _Engine(robot, setup)  # validates the options and the object once, here
    slices = chunk_slices(n, chunk_size)
    within_limits = not options.get("allow_outside_limits", False)
    chunks = ((setup, _checked(robot.model, Q, s, within_limits)) for s in slices)
    results = map_chunks(
        _sweep_chunk,
        chunks,
        local=robot,
        recipe=recipe,
        client=client,
        sizes=[s.stop - s.start for s in slices],
        progress=progress,
    )
    nv, k = robot.model.nv, len(first.inputs.held.contacts)
    out = _Chunk.zeros(n, nv, k, 0)  # the forces are gathered as friction use
    friction = np.zeros((n, k))
    contact0 = first.grasp0.contacts[0]
    model = contact0.model
    for s, chunk in zip(slices, results):
        for field in dataclasses.fields(_Chunk):
            if field.name != "forces":
                getattr(out, field.name)[s] = getattr(chunk, field.name)
        f = chunk.forces.reshape(len(chunk.forces), k, model.dim)
        friction[s] = friction_utilisation(f, model, contact0.mu, contact0.gamma)
    for field in dataclasses.fields(_Chunk):
        _frozen(getattr(out, field.name))
    found = (out.capacity, out.capacity_status, out.binding_joints, out.binding_contacts)
    capacity_arrays = found if capacity else (None, None, None, None)
    return Sweep(
        robot=robot.name,
        joint_names=first.joint_names,
        contact_names=tuple(c.name for c in first.inputs.held.contacts),
        first_held=first.inputs.held,
        hand_joint=robot.model.names[first.anchor],
        aMo=None if replace_each else first.aMo,
        status=out.status,
        utilisation=out.utilisation,
        most_loaded=out.most_loaded,
        margin=out.margin,
        capacity=capacity_arrays[0],
        capacity_status=capacity_arrays[1],
        binding_joints=capacity_arrays[2],
        binding_contacts=capacity_arrays[3],
        capacity_quantity="mass" if options["capacity_direction"] is None else "task_wrench_scale",
        friction_utilisation=_frozen(friction),
        object_position=out.object_position,
        object_rotation=out.object_rotation,
    )
