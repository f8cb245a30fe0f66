"""Contact forces that hold an object (Murray, Li and Sastry 1994, section 5.5), solved with PIQP.

Unknowns are the stacked contact forces ``f`` (m,) in the contact bases; the
polyhedral cones enter in face form ``H f <= 0`` (see :mod:`statics.model.cones`),
equilibrium is ``G f = -w_ext`` (object frame). Objectives:

- ``min_norm``: ``min f^T W f`` (W diagonal, identity by default);
- ``max_margin``: ``max t`` subject to ``H_i (f_i - t e_z) <= 0`` for every
  contact, i.e. the forces whose smallest normal-force slack ``t`` [N] is
  largest (robust to slip); needs an upper bound on the normal forces.

Optional per-contact normal-force bounds ``f_min <= f_z <= f_max`` [N].
The problem is built once; :meth:`ContactForceSolver.solve` re-solves it for a
new wrench with PIQP's ``update`` (only ``b`` changes). Problems with more than
:data:`SPARSE_ABOVE_DIM` force components use PIQP's sparse interface, which is
faster there (the faces ``H`` are block-diagonal); smaller ones the dense one
(``benchmarks/scaling.py`` measures both).

The QP solver is PIQP (the default) or DAQP (``solver="daqp"``, the ``fast``
extra: an active-set solver, fast on small dense problems, always dense).
:meth:`ContactForceSolver.solve_many` solves a batch of wrenches into one
:class:`ContactForcesBatch`, re-using the optimal active sets it has found:
each candidate is accepted only with a KKT certificate
(:mod:`statics.solvers.active_set`), the rest go to the QP solver.

When no forces in the cones resist the wrench the result is ``INFEASIBLE``
and its forces are the least-violating ones: in the cones and bounds, with
``||G f + w_ext||`` as small as possible; ``residual_wrench`` is then the part
of the load the grasp cannot resist. A solver failure (of either solve) is
``MAX_ITER`` or ``NUMERICAL_ERROR``, never ``INFEASIBLE``
(:mod:`statics.solvers.result`).
"""

from __future__ import annotations

import enum
import functools
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from statics.analysis.quality.metrics import characteristic_length
from statics.choices import Choice
from statics.exceptions import InvalidValueError, NoSolutionError, ShapeError
from statics.limits import MAX_LOAD
from statics.model.cones import (
    DEFAULT_EDGES,
    ConeApproximation,
    check_edges,
    cone_margin,
    friction_utilisation,
)
from statics.model.grasp import Grasp
from statics.model.rank import numerical_rank
from statics.solvers import (
    DEFAULT_EPS,
    ActiveSetCache,
    Block,
    ClarabelProblem,
    DaqpProblem,
    PiqpProblem,
    Primal,
    QpOptimum,
    QpSolver,
    QuadraticProgram,
    SolverStatus,
    qp_problem,
)
from statics.validation import (
    as_array,
    as_float_array,
    as_int,
    as_real,
    check_instance,
    check_rotations,
    freeze,
    read_only,
)

#: Absolute tolerance on the equilibrium and cone residuals of a solution.
SOLUTION_TOLERANCE = 1e-8
#: Regularisation of the least-violation problem solved for infeasible wrenches.
_LEAST_VIOLATION_REG = 1e-6
#: Largest ratio of the largest to the smallest weight of ``min_norm``: only the ratios
#: change the optimum (the weights are divided by their largest), and beyond 1e12 the
#: QP's Hessian is singular to round-off.
MAX_WEIGHT_RATIO = 1e12
#: Largest solver tolerance accepted (larger ones return forces off by more than newtons).
MAX_SOLVER_EPS = 1e-3
#: Largest iteration limit accepted (a converging solve takes tens of iterations).
MAX_SOLVER_ITERATIONS = 100_000
#: Problems with more force components than this use PIQP's sparse interface.
SPARSE_ABOVE_DIM = 16
#: Default iteration limits: PIQP's interior-point iterations; DAQP's active-set changes
#: (its LPs, ``max_margin``, take proximal outer iterations too).
MAX_ITER = {QpSolver.PIQP: 200, QpSolver.DAQP: 2000}
#: Most optimal active sets :meth:`ContactForceSolver.solve_many` keeps.
ACTIVE_SET_CAPACITY = 128
#: A contact whose forces are all below this [N, N m] is unloaded, in a learned active set.
UNLOADED_FORCE = 1e-7


class ForceStatus(enum.Enum):
    """Outcome of a contact-force solve."""

    OPTIMAL = "optimal"
    INFEASIBLE = "infeasible"  # no forces in the cones (and bounds) resist the wrench
    MAX_ITER = "max_iter"
    NUMERICAL_ERROR = "numerical_error"


class Objective(Choice):
    """What :class:`ContactForceSolver` optimises (the budget's choices: ``BudgetObjective``)."""

    MIN_NORM = "min_norm"
    MAX_MARGIN = "max_margin"


def force_status(status: SolverStatus) -> ForceStatus:
    """The force status of a solver's status: a solver failure is never ``INFEASIBLE``."""
    if status is SolverStatus.OPTIMAL:
        return ForceStatus.OPTIMAL
    if status is SolverStatus.INFEASIBLE:
        return ForceStatus.INFEASIBLE
    if status is SolverStatus.MAX_ITER:
        return ForceStatus.MAX_ITER
    return ForceStatus.NUMERICAL_ERROR


#: :func:`force_status` of every solver status.
_FORCE_STATUS = {status: force_status(status) for status in SolverStatus}


def failure_status(status: SolverStatus) -> ForceStatus:
    """The status of a failed solve that had to succeed: ``MAX_ITER`` or ``NUMERICAL_ERROR``."""
    return ForceStatus.MAX_ITER if status is SolverStatus.MAX_ITER else ForceStatus.NUMERICAL_ERROR


@dataclass(frozen=True)
class ContactForces:
    """Contact forces for one external wrench.

    The arrays are read-only, and the result's own: the solver copies the caller's wrench,
    so changing the caller's arrays later changes nothing.

    Attributes:
        status: ``OPTIMAL``, or why not (``MAX_ITER`` and ``NUMERICAL_ERROR``: the
            solver failed, and the forces are its last iterate).
        forces: stacked contact forces ``f`` (m,) [N, N m], in each contact's basis.
        w_ext: external object wrench (6,) [N, N m], object frame.
        residual_wrench: ``G f + w_ext`` (6,): zero when the load is resisted.
        margin: for ``max_margin``, the optimal smallest normal-force slack ``t`` [N];
            otherwise the smallest polyhedral margin of the forces.
        objective: what the forces optimise: an :class:`Objective`, or
            ``BudgetObjective.TORQUE_AWARE`` for the torque budget's forces.
        approximation, edges: the polyhedral cones.
        solve_time: wall time of the solve(s) [s].
        iterations: solver iterations.
        grasp: the grasp the forces act through.
    """

    status: ForceStatus
    forces: np.ndarray
    w_ext: np.ndarray
    residual_wrench: np.ndarray
    margin: float
    objective: Choice
    approximation: ConeApproximation
    edges: int
    solve_time: float
    iterations: int
    grasp: Grasp

    def __post_init__(self) -> None:
        freeze(self.forces, self.w_ext, self.residual_wrench)

    def __bool__(self) -> bool:
        return self.status is ForceStatus.OPTIMAL

    @property
    def residual(self) -> float:
        """``||G f + w_ext||`` [N, N m]."""
        return float(np.linalg.norm(self.residual_wrench))

    @property
    def contact_forces(self) -> list[np.ndarray]:
        """Each contact's force in its basis."""
        return self.grasp.split(self.forces)

    @functools.cached_property
    def cone_margins(self) -> np.ndarray:
        """Normal-force slack of each contact in its exact cone (k,) [N]; > 0 inside."""
        return np.array(
            [
                cone_margin(f, c.model, c.mu, c.gamma)
                for f, c in zip(self.contact_forces, self.grasp.contacts)
            ]
        )

    @functools.cached_property
    def polyhedral_margins(self) -> np.ndarray:
        """Normal-force slack of each contact in the polyhedral cone used (k,) [N]."""
        cones = self.grasp.cones(self.edges, self.approximation)
        return np.array([cone.margin(f) for f, cone in zip(self.contact_forces, cones)])

    @functools.cached_property
    def friction_utilisation(self) -> np.ndarray:
        """``max(|f_t| / (mu f_z), |m_z| / (gamma f_z))`` of each contact (k,); 1 = slipping."""
        return np.array(
            [
                friction_utilisation(f, c.model, c.mu, c.gamma)
                for f, c in zip(self.contact_forces, self.grasp.contacts)
            ]
        )


@dataclass(frozen=True)
class ContactForcesBatch:
    """Contact forces for N external wrenches (:meth:`ContactForceSolver.solve_many`).

    ``batch[i]`` is the :class:`ContactForces` of wrench i, equal (to the solver's
    tolerance) to ``solver.solve(W_ext[i])``; iterating gives them in order.
    The arrays are made read-only in place: the batch takes arrays of its own.

    Attributes:
        status: :class:`ForceStatus` of each wrench (N,) (an object array).
        forces: (N, m) [N, N m]; w_ext, residual_wrench: (N, 6).
        margin: (N,) [N], as in :class:`ContactForces`.
        certified: (N,) whether the forces came from a re-used active set with a KKT
            certificate (True) or from the QP solver (False).
        iterations: QP solver iterations of each wrench (N,) (0 when certified).
        solve_time: wall time of the whole batch [s].
        objective, approximation, edges, grasp: as in :class:`ContactForces`.
    """

    status: np.ndarray
    forces: np.ndarray
    w_ext: np.ndarray
    residual_wrench: np.ndarray
    margin: np.ndarray
    certified: np.ndarray
    iterations: np.ndarray
    solve_time: float
    objective: Choice
    approximation: ConeApproximation
    edges: int
    grasp: Grasp

    def __post_init__(self) -> None:
        freeze(
            self.status,
            self.forces,
            self.w_ext,
            self.residual_wrench,
            self.margin,
            self.certified,
            self.iterations,
        )

    def __len__(self) -> int:
        return len(self.status)

    def __getitem__(self, i: int) -> ContactForces:
        return ContactForces(
            status=self.status[i],
            forces=self.forces[i],
            w_ext=self.w_ext[i],
            residual_wrench=self.residual_wrench[i],
            margin=float(self.margin[i]),
            objective=self.objective,
            approximation=self.approximation,
            edges=self.edges,
            solve_time=self.solve_time / len(self),
            iterations=int(self.iterations[i]),
            grasp=self.grasp,
        )

    def __iter__(self) -> Iterator[ContactForces]:
        return (self[i] for i in range(len(self)))

    @property
    def optimal(self) -> np.ndarray:
        """Whether each wrench is held (status ``OPTIMAL``) (N,)."""
        return self.status == ForceStatus.OPTIMAL

    @property
    def hit_rate(self) -> float:
        """Fraction of the wrenches answered by a certified active set."""
        return float(self.certified.mean()) if len(self) else 0.0

    @functools.cached_property
    def friction_utilisation(self) -> np.ndarray:
        """``max(|f_t| / (mu f_z), |m_z| / (gamma f_z))`` per wrench and contact (N, k)."""
        return np.stack(
            [
                friction_utilisation(self.forces[:, s], c.model, c.mu, c.gamma)
                for s, c in zip(self.grasp.slices, self.grasp.contacts)
            ],
            axis=-1,
        ).reshape(len(self), len(self.grasp))

    @functools.cached_property
    def cone_margins(self) -> np.ndarray:
        """Normal-force slack of each contact in its exact cone (N, k) [N]; > 0 inside."""
        return np.stack(
            [
                cone_margin(self.forces[:, s], c.model, c.mu, c.gamma)
                for s, c in zip(self.grasp.slices, self.grasp.contacts)
            ],
            axis=-1,
        ).reshape(len(self), len(self.grasp))


def _margin(H_f: np.ndarray) -> float:
    """The smallest polyhedral margin ``-max(H f)`` [N] (read at ``argmax``, which costs
    less than ``max``); inf without faces (rigid attachments)."""
    return -H_f.item(H_f.argmax()) if H_f.size else np.inf


def _coned(grasp: Grasp) -> np.ndarray:
    """Which contacts have a friction cone (k,) bool (not the rigid attachments)."""
    return np.array([c.model.has_cone for c in grasp.contacts])


def _bounded_normals(grasp: Grasp) -> list[int]:
    """The entries of ``f`` that are normal forces of contacts with a cone (bounded)."""
    contacts = zip(grasp.slices, grasp.contacts)
    return [s.start + c.model.normal_index for s, c in contacts if c.model.has_cone]


def _cone_constraints(
    grasp: Grasp, edges: int, approximation: ConeApproximation
) -> tuple[np.ndarray, tuple[np.ndarray, ...]]:
    """The cones as constraints on the forces ``f``: rows ``R`` of ``R f <= 0`` and
    second-order blocks ``M_i`` (``M_i f`` in Q): the polyhedral faces ``H`` and no block,
    or the exact cones' ``-N`` and blocks (:meth:`Grasp.exact_cones`)."""
    if approximation.polyhedral:
        return grasp.face_matrix(edges, approximation), ()
    nonneg, second_order = grasp.exact_cones()
    return -nonneg, second_order


def _shifted(
    rows: np.ndarray, cones: tuple[np.ndarray, ...], normal: list[int]
) -> tuple[np.ndarray, tuple[np.ndarray, ...]]:
    """The constraints of :func:`_cone_constraints` on ``f - t e_n`` over ``x = (f, t)``
    (``e_n``: ones at the normal forces ``normal``): every contact's force with its normal
    force less ``t`` in its cone."""
    e_n = np.zeros(rows.shape[1])
    e_n[normal] = 1.0

    def shift(M: np.ndarray) -> np.ndarray:
        return np.hstack([M, -(M @ e_n)[:, None]])

    return shift(rows), tuple(shift(M) for M in cones)


def _normal_bounds(
    grasp: Grasp,
    normal_bounds: npt.ArrayLike | None,
    max_normal_force: float | None,
) -> np.ndarray:
    """Per-contact ``[f_min, f_max]`` (k, 2) [N] from the user's options."""
    k = len(grasp)
    bounds = np.zeros((k, 2))
    bounds[:, 1] = np.inf
    if normal_bounds is not None:
        given = as_float_array("normal_bounds", normal_bounds)
        if given.shape == (2,):
            given = np.tile(given, (k, 1))
        if given.shape != (k, 2):
            raise ShapeError("normal_bounds", given.shape, f"(2,) or ({k}, 2)")
        if np.any(np.isnan(given)) or np.any(given[:, 0] < 0.0) or np.any(np.isinf(given[:, 0])):
            raise InvalidValueError(
                "normal_bounds", given, "finite f_min >= 0 [N] and f_max >= f_min (inf allowed)"
            )
        bounds = given
    if max_normal_force is not None:
        f_max = as_real("max_normal_force", max_normal_force, "a finite value > 0 [N]")
        if not f_max > 0.0:
            raise InvalidValueError("max_normal_force", max_normal_force, "a value > 0 [N]")
        bounds[:, 1] = np.minimum(bounds[:, 1], f_max)
    if np.any(bounds[:, 1] < bounds[:, 0]):
        raise InvalidValueError("normal_bounds", bounds, "f_max >= f_min for every contact")
    return bounds


def _weights(weights: npt.ArrayLike, m: int) -> np.ndarray:
    """The diagonal weights (m,) scaled to a largest of 1 (the same optimum: only their
    ratios matter)."""
    W = as_array("weights", weights, (m,))
    if np.any(W <= 0.0) or W.max() / MAX_WEIGHT_RATIO > W.min():
        raise InvalidValueError(
            "weights", W, f"positive diagonal weights (m,), max/min <= {MAX_WEIGHT_RATIO:g}"
        )
    return W / W.max()


def _wrenches(name: str, value: npt.ArrayLike, shape: tuple[int | None, ...]) -> np.ndarray:
    """``value`` as finite float wrenches of ``shape`` [N, N m] whose every entry is at
    most :data:`~statics.limits.MAX_LOAD` in magnitude: the one rule of every wrench input.

    Raises:
        ShapeError, NonFiniteError, InvalidValueError: as
            :func:`~statics.validation.as_array` raises them.
    """
    return as_array(name, value, shape, MAX_LOAD, f"loads of at most {MAX_LOAD:g} [N, N m]")


class ContactForceSolver:
    """Contact-force problem for one grasp, built once and re-solved per wrench.

    Args:
        grasp: the contacts.
        cone: polyhedral approximation, ``"inner"`` (conservative) or ``"outer"``.
        edges: polygon edges n of each friction disc (>= 3).
        objective: ``"min_norm"`` or ``"max_margin"``.
        weights: positive diagonal ``W`` (m,) of ``f^T W f`` (``min_norm`` only).
        normal_bounds: ``[f_min, f_max]`` [N], for all contacts (2,) or each (k, 2).
        max_normal_force: upper bound on every normal force [N]; required (or a
            finite ``f_max``) for ``max_margin``.
        eps: the QP solver's absolute tolerance (DAQP: its primal feasibility tolerance).
        max_iter: the QP solver's iteration limit (None: :data:`MAX_ITER` of the solver).
        solver: ``"piqp"`` (default) or ``"daqp"`` (the ``fast`` extra; dense, for small
            problems): see :class:`statics.solvers.QpSolver`.
        internal_constraint: rows ``C`` (d, m) of ``C f = 0``, internal forces the forces
            must not use (the passive internal forces of a hyperstatic grasp,
            :mod:`statics.manipulator.passive`); None or (0, m): none.

    Attributes:
        sparse: whether PIQP's sparse interface solves it (more than
            :data:`SPARSE_ABOVE_DIM` force components, PIQP only), else a dense one.

    Raises:
        MissingDependencyError: ``solver="daqp"`` and DAQP is not installed.
    """

    def __init__(
        self,
        grasp: Grasp,
        cone: ConeApproximation | str = ConeApproximation.INNER,
        edges: int = DEFAULT_EDGES,
        objective: Objective | str = Objective.MIN_NORM,
        weights: npt.ArrayLike | None = None,
        normal_bounds: npt.ArrayLike | None = None,
        max_normal_force: float | None = None,
        eps: float = DEFAULT_EPS,
        max_iter: int | None = None,
        solver: QpSolver | str = QpSolver.PIQP,
        internal_constraint: npt.ArrayLike | None = None,
    ) -> None:
        if not isinstance(grasp, Grasp):
            raise InvalidValueError("grasp", grasp, "a statics.Grasp")
        eps = as_real("eps", eps, f"a finite tolerance in (0, {MAX_SOLVER_EPS:g}]")
        if not 0.0 < eps <= MAX_SOLVER_EPS:
            raise InvalidValueError("eps", eps, f"a finite tolerance in (0, {MAX_SOLVER_EPS:g}]")
        if max_iter is not None:
            max_iter = as_int("max_iter", max_iter, 1, MAX_SOLVER_ITERATIONS)
        self.grasp = grasp
        self.approximation = ConeApproximation.parse(cone)
        self.objective = Objective.parse(objective)
        self.edges = check_edges(edges)
        self._G = grasp.grasp_map()
        # Equilibrium rows as [f; tau / L] (L: the grasp's characteristic length) in the
        # QP: the same constraint, solved equally well in any unit of length.
        length = characteristic_length(grasp)
        rows = np.array([1.0, 1.0, 1.0, 1.0 / length, 1.0 / length, 1.0 / length])
        self._b_of_w = -rows  # b = _b_of_w * w_ext
        self._cone_rows, self._second_order = _cone_constraints(
            grasp, self.edges, self.approximation
        )
        self.normal_bounds = _normal_bounds(grasp, normal_bounds, max_normal_force)
        self.solver = QpSolver.parse(solver)
        self._eps = eps
        self._max_iter = MAX_ITER[self.solver] if max_iter is None else max_iter
        m = grasp.dim
        C = np.zeros((0, m)) if internal_constraint is None else internal_constraint
        self.internal_constraint = read_only(as_array("internal_constraint", C, (None, m)))
        self._internal = np.zeros(len(self.internal_constraint))  # its right-hand side
        normal = _bounded_normals(grasp)
        x_lower, x_upper = np.full(m, -np.inf), np.full(m, np.inf)
        x_lower[normal], x_upper[normal] = self.normal_bounds[_coned(grasp)].T
        self._program, self._cones, (x_lower, x_upper) = self._main_program(
            rows, weights, max_normal_force, normal, (x_lower, x_upper)
        )
        self.sparse = self.solver is QpSolver.PIQP and m > SPARSE_ABOVE_DIM
        self._problem = self._qp(self._program, "contact forces", self._cones)
        self._x_bounds = (x_lower[:m], x_upper[:m])
        # Each wrench is solved for the forces over a load scale s (``_scale``), so that
        # every tolerance is relative to the load; the bounds then scale too, unless they
        # are 0 and inf (the same in any scale).
        bounded = np.isfinite(x_lower) & (x_lower != 0.0) | np.isfinite(x_upper)
        self._bounds = (x_lower, x_upper) if bounded.any() else None
        finite = np.r_[x_lower[np.isfinite(x_lower)], x_upper[np.isfinite(x_upper)]]
        self._bound_scale = float(np.max(np.abs(finite), initial=0.0))
        self._last_scale = 1.0  # the scale of the main QP's last solve
        self._least_violation: PiqpProblem | DaqpProblem | ClarabelProblem | None = None
        self._GH = np.vstack([self._G, self._cone_rows])  # residual and rows in one product
        self._dim, self._max_margin = m, self.objective is Objective.MAX_MARGIN
        self._cache: ActiveSetCache | None = None

    def _main_program(
        self,
        rows: np.ndarray,
        weights: npt.ArrayLike | None,
        max_normal_force: float | None,
        normal: list[int],
        bounds: tuple[np.ndarray, np.ndarray],
    ) -> tuple[QuadraticProgram, tuple[np.ndarray, ...], tuple[np.ndarray, np.ndarray]]:
        """The main QP over ``f`` (min-norm: ``min f^T W f``) or ``(f, t)`` (max-margin:
        ``max t``, each ``f_i - t e_n`` in its cone), with its second-order cones and its
        variable bounds."""
        m, (x_lower, x_upper) = self.grasp.dim, bounds
        equalities = np.vstack([rows[:, None] * self._G, self.internal_constraint])
        G_in, cones = self._cone_rows, self._second_order
        if self.objective is Objective.MIN_NORM:
            P, c = np.eye(m) if weights is None else np.diag(_weights(weights, m)), np.zeros(m)
            A = equalities
        else:
            if weights is not None:
                raise InvalidValueError("weights", weights, "None for 'max_margin'")
            if not np.all(np.isfinite(self.normal_bounds[:, 1])):
                raise InvalidValueError(
                    "max_normal_force", max_normal_force, "a finite bound [N] for 'max_margin'"
                )
            P, c = np.zeros((m + 1, m + 1)), np.r_[np.zeros(m), -1.0]
            A = np.hstack([equalities, np.zeros((len(equalities), 1))])
            G_in, cones = _shifted(G_in, cones, normal)  # (f - t e_n) in the cones
            x_lower, x_upper = np.r_[x_lower, -np.inf], np.r_[x_upper, np.inf]
        h = np.zeros(G_in.shape[0])
        program = QuadraticProgram(P, c, A, np.zeros(len(A)), G_in, h, x_lower, x_upper)
        return program, cones, (x_lower, x_upper)

    @property
    def kept_active_sets(self) -> int:
        """How many optimal active sets :meth:`solve_many` keeps for re-use now (at most
        :data:`ACTIVE_SET_CAPACITY`; 0 before its first call, for ``max_margin`` and for
        a grasp map of rank < 6, whose sets are never kept)."""
        return 0 if self._cache is None else len(self._cache)

    def _active_sets(self) -> ActiveSetCache | None:
        """The min-norm family's active-set cache, built on first use; None for
        ``max_margin`` and the exact cones."""
        if self.objective is not Objective.MIN_NORM or not self.approximation.polyhedral:
            return None
        if self._cache is None:
            self._cache = self._active_set_cache()
        return self._cache

    def _qp(
        self, program: QuadraticProgram, name: str, cones: tuple[np.ndarray, ...] = ()
    ) -> PiqpProblem | DaqpProblem | ClarabelProblem:
        """``program`` set up in this solver's QP solver, with its options (Clarabel, with
        the second-order ``cones``, for the exact cones)."""
        if not self.approximation.polyhedral:
            return ClarabelProblem(program, cones, name=name)
        return qp_problem(
            self.solver,
            program,
            sparse=self.sparse,
            eps=self._eps,
            max_iter=self._max_iter,
            name=name,
        )

    def _active_set_cache(self) -> ActiveSetCache:
        """The min-norm problem as a family in ``b = -w_ext``: faces ``H f <= 0``, then the
        normal bounds that the cones do not imply (``f_z >= f_min > 0``, ``f_z <= f_max``).
        A grasp map of rank < 6 makes every KKT matrix singular: no sets are kept."""
        lower, upper = self._x_bounds
        raised = np.flatnonzero(lower > 0.0)  # f_z >= 0 itself is implied by every cone
        capped = np.flatnonzero(np.isfinite(upper))
        C, d = self._cone_rows, np.zeros(self._cone_rows.shape[0])
        if raised.size or capped.size:
            eye = np.eye(self.grasp.dim)
            C = np.vstack([C, -eye[raised], eye[capped]])
            d = np.concatenate([d, -lower[raised], upper[capped]])
        blocks, row = [], 0
        cones = self.grasp.cones(self.edges, self.approximation)
        for entries, cone in zip(self.grasp.slices, cones):
            blocks.append(Block(entries, slice(row, row + cone.faces.shape[0]), cone.span))
            row += cone.faces.shape[0]
        capacity = ACTIVE_SET_CAPACITY if numerical_rank(self._G) == 6 else 0
        tolerances = SOLUTION_TOLERANCE, UNLOADED_FORCE
        A = np.vstack([self._G, self.internal_constraint])
        return ActiveSetCache(self._program.P, A, C, d, blocks, *tolerances, capacity)

    def _family_b(self, W: np.ndarray) -> np.ndarray:
        """The active-set family's right-hand sides of wrenches ``W`` (N, 6): ``[-w; 0]``."""
        return np.hstack([-W, np.zeros((len(W), len(self._internal)))])

    def solve(
        self, w_ext: npt.ArrayLike, raise_on_failure: bool = False, polish: bool = False
    ) -> ContactForces:
        """Contact forces resisting the external object wrench ``w_ext`` (6,) [N, N m].

        ``polish`` (min-norm): the QP solver's optimum is replaced by the exact optimum
        of its own active set where that set meets the KKT conditions (as in
        :meth:`solve_many`), so that the answer is the optimum to rounding.

        Raises:
            NoSolutionError: the status is not ``OPTIMAL`` and ``raise_on_failure``.
        """
        start = time.perf_counter()
        w = _wrenches("w_ext", w_ext, (6,))
        result = self._solve(w)
        if polish:
            result = self._polished(result, w, start)
        if raise_on_failure and not result:
            raise NoSolutionError("contact forces", result)
        return result

    def _polished(self, result: ContactForces, w: np.ndarray, start: float) -> ContactForces:
        """``result`` of the main QP's last solve, with the exact optimum of its active set
        where that certifies it (min-norm; otherwise ``result`` itself)."""
        cache = self._active_sets()
        if cache is None or result.status is not ForceStatus.OPTIMAL:
            return result
        f = cache.polish(result.forces, self._duals(), self._family_b(w[None])[0])
        if f is None:
            return result
        GH_f = self._GH.dot(f)
        margin = self._margin(f, GH_f)
        return self._result(result.status, f, GH_f, w, margin, result.iterations, start)

    def _solve(self, w: np.ndarray) -> ContactForces:
        """The forces for a checked wrench (the main QP's duals: ``self._problem.duals()``)."""
        start = time.perf_counter()
        status, f, GH_f, margin, iterations = self._forces(w)
        return self._result(status, f, GH_f, w, margin, iterations, start)

    def _margin(self, f: np.ndarray, GH_f: np.ndarray) -> float:
        """The smallest normal-force slack [N] of forces ``f`` in the cones solved with:
        the polyhedral one ``-max(H f)`` (``GH_f``: ``[G; H] f``), or the exact one."""
        if self.approximation.polyhedral:
            return _margin(GH_f[6:])
        return float(
            min(
                cone_margin(f[s], c.model, c.mu, c.gamma)
                for s, c in zip(self.grasp.slices, self.grasp.contacts)
            )
        )

    def _scale(self, w: np.ndarray) -> float:
        """The load scale s [N] of a wrench: its largest force or torque over the length of
        the equilibrium rows, or the largest bound on a normal force (1 when both are 0)."""
        s = max(float(np.abs(self._b_of_w * w).max()), self._bound_scale)
        return s if s > 0.0 else 1.0

    def _scaled_bounds(self, s: float, n: int | None = None) -> dict[str, np.ndarray]:
        """The main QP's variable bounds over ``s`` (their first ``n``: the forces'), none
        to update when they are 0 and inf."""
        if self._bounds is None:
            return {}
        lower, upper = self._bounds
        return {"x_lower": lower[:n] / s, "x_upper": upper[:n] / s}

    def _duals(self) -> np.ndarray:
        """The inequality multipliers of the main QP's last solve, in the forces' units."""
        return self._last_scale * self._problem.duals()[1]

    def _forces(self, w: np.ndarray) -> tuple[ForceStatus, np.ndarray, np.ndarray, float, int]:
        """What :meth:`_solve` finds for a checked wrench, before its result is built: the
        status, the forces ``f`` (read-only), their ``[G; H] f``, the margin, iterations.

        The QP is solved for ``f / s`` (:meth:`_scale`): the same optimum, with the
        solver's tolerances relative to the load."""
        s = self._last_scale = self._scale(w)
        b = np.concatenate((self._b_of_w * (w / s), self._internal))
        solver_status, x_scaled, iterations = self._problem.resolve(b=b, **self._scaled_bounds(s))
        x = s * x_scaled
        freeze(x)
        status = _FORCE_STATUS[solver_status]
        f = x[: self._dim] if self._max_margin else x  # max_margin: x = (f, t)
        GH_f = self._GH.dot(f)
        margin = float(x[-1]) if self._max_margin else self._margin(f, GH_f)
        # Outside the cones by more than the tolerance, relative to the load and the forces.
        if status is ForceStatus.OPTIMAL and margin < -SOLUTION_TOLERANCE * max(
            s, float(np.abs(f).max())
        ):
            status = ForceStatus.INFEASIBLE  # resisted only with forces outside the cones
        if status is ForceStatus.INFEASIBLE:
            least_status, f, least_iterations = self._least_violation_forces(w, s)
            iterations += least_iterations
            GH_f = self._GH.dot(f)
            margin = self._margin(f, GH_f)
            if least_status is not SolverStatus.OPTIMAL:
                status = failure_status(least_status)
            elif self._resisted(GH_f[:6] + w, margin, s):  # the solver judged wrongly
                status = ForceStatus.NUMERICAL_ERROR
        return status, f, GH_f, margin, iterations

    def _resisted(self, residual: np.ndarray, margin: float, s: float) -> bool:
        """Whether forces of equilibrium residual ``residual`` and cone margin ``margin``
        resist the load of scale ``s`` (to :data:`SOLUTION_TOLERANCE`, relative)."""
        tolerance = SOLUTION_TOLERANCE * s
        return bool(np.abs(self._b_of_w * residual).max() <= tolerance and margin >= -tolerance)

    def _result(
        self,
        status: ForceStatus,
        f: np.ndarray,
        GH_f: np.ndarray,
        w: np.ndarray,
        margin: float,
        iterations: int,
        start: float,
    ) -> ContactForces:
        """The result of forces ``f`` for the wrench ``w``, with ``GH_f`` their
        ``[G; H] f``; ``start``: when the solve began."""
        return ContactForces(
            status=status,
            forces=f,
            w_ext=w.copy(),
            residual_wrench=GH_f[:6] + w,
            margin=margin,
            objective=self.objective,
            approximation=self.approximation,
            edges=self.edges,
            solve_time=time.perf_counter() - start,
            iterations=iterations,
            grasp=self.grasp,
        )

    def solve_many(self, W_ext: npt.ArrayLike, polish: bool = False) -> ContactForcesBatch:
        """Contact forces for each row of ``W_ext`` (N, 6) [N, N m], as one batch.

        Min-norm problems re-use the optimal active sets found so far (kept across
        calls, at most :data:`ACTIVE_SET_CAPACITY`): a candidate is accepted only when
        it meets the KKT conditions to :data:`SOLUTION_TOLERANCE` (equilibrium,
        stationarity, forces in the cones and bounds, multipliers in the dual cones),
        so every certified answer is the optimum; the other wrenches are solved by
        the QP solver, as :meth:`solve` does, and their active sets are learned.
        ``polish``: every answer of the QP solver whose own active set certifies it is
        replaced by that exact optimum (so that an answer is the same, to rounding,
        whichever wrenches came before it; min-norm only). ``max_margin`` problems (LPs)
        all go to the QP solver.
        """
        W = _wrenches("W_ext", W_ext, (None, 6))
        start = time.perf_counter()
        N, m = len(W), self.grasp.dim
        status = np.full(N, ForceStatus.OPTIMAL, dtype=object)
        forces = np.zeros((N, m))
        margin = np.zeros(N)
        iterations = np.zeros(N, dtype=int)

        def solve_one(i: int) -> QpOptimum | None:
            status[i], f, _, margin[i], iterations[i] = self._forces(W[i])
            forces[i] = f
            if status[i] is not ForceStatus.OPTIMAL:
                return None
            return f, self._duals  # the main QP's last solve

        cache = self._active_sets()
        if cache is None:
            certified = np.zeros(N, dtype=bool)
            for i in range(N):
                solve_one(i)
        else:
            certified, X = cache.solve(self._family_b(W), solve_one, polish)
            forces[certified] = X[certified]
            H_f = forces[certified] @ self._cone_rows.T
            margin[certified] = -H_f.max(axis=1, initial=-np.inf)  # inf without faces (rigid)
        return ContactForcesBatch(
            status=status,
            forces=forces,
            w_ext=W.copy(),
            residual_wrench=forces @ self._G.T + W,
            margin=margin,
            certified=certified,
            iterations=iterations,
            solve_time=time.perf_counter() - start,
            objective=self.objective,
            approximation=self.approximation,
            edges=self.edges,
            grasp=self.grasp,
        )

    def _least_violation_forces(self, w_ext: np.ndarray, s: float) -> Primal:
        """``min ||G f + w_ext||^2`` over forces in the cones and bounds (always feasible),
        with the internal constraint; solved for ``f / s`` as the main QP is."""
        if self._least_violation is None:
            m, (lower, upper) = self.grasp.dim, self._x_bounds
            P = self._G.T @ self._G + _LEAST_VIOLATION_REG * np.eye(m)
            H, h = self._cone_rows, np.zeros(self._cone_rows.shape[0])
            C = self.internal_constraint
            A, b = (C, self._internal) if len(C) else (None, None)
            program = QuadraticProgram(P, np.zeros(m), A, b, H, h, lower, upper)
            self._least_violation = self._qp(program, "least-violation forces", self._second_order)
        status, f_scaled, iterations = self._least_violation.resolve(
            c=self._G.T @ (w_ext / s), **self._scaled_bounds(s, self._dim)
        )
        f = s * f_scaled
        freeze(f)
        return status, f, iterations


def contact_forces(
    grasp: Grasp,
    w_ext: npt.ArrayLike,
    objective: Objective | str = Objective.MIN_NORM,
    cone: ConeApproximation | str = ConeApproximation.INNER,
    edges: int = DEFAULT_EDGES,
    raise_on_failure: bool = False,
    **options: Any,
) -> ContactForces:
    """One-call contact forces; ``options`` go to :class:`ContactForceSolver`."""
    check_instance("grasp", grasp, Grasp, "a statics.Grasp")
    if not isinstance(raise_on_failure, (bool, np.bool_)):
        raise InvalidValueError("raise_on_failure", raise_on_failure, "True or False")
    solver = ContactForceSolver(grasp, cone=cone, edges=edges, objective=objective, **options)
    return solver.solve(w_ext, raise_on_failure=raise_on_failure)


def gravity_wrench(
    mass: float, oRw: npt.ArrayLike, gravity_w: Sequence[float] = (0, 0, -9.81)
) -> np.ndarray:
    """Object-frame wrench (6,) of gravity on a mass [kg] whose centre is the object origin.

    ``oRw`` rotates world vectors into the object frame (a rotation matrix).

    Raises:
        InvalidValueError: a mass not in [0, :data:`~statics.limits.MAX_LOAD`] kg.
        InvalidRotationError, ShapeError, NonFiniteError: ``oRw`` is not a rotation, or
            ``gravity_w`` is not a finite (3,) vector.
    """
    allowed = f"a finite mass in [0, {MAX_LOAD:g}] [kg]"
    mass = as_real("mass", mass, allowed)
    if not 0.0 <= mass <= MAX_LOAD:
        raise InvalidValueError("mass", mass, allowed)
    R = check_rotations("oRw", as_array("oRw", oRw, (3, 3)))
    g = as_array("gravity_w", gravity_w, (3,))
    return np.r_[R @ (mass * g), np.zeros(3)]
