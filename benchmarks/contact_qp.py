"""1. Contact-force QP: ours against what a user would pick instead.

The problem (min-norm contact forces): ``min f^T f`` subject to ``G f = -w``,
``H f <= 0`` (inner polyhedral cones with n edges) and ``f_z >= 0``, for k
soft fingers on a sphere (``benchmarks/problems.py``). Each method solves it
for the same wrenches; the exact second-order-cone variant solves
``|f_t| <= mu f_z, |m_z| <= gamma f_z`` instead.

Answer check: every method's forces must match the reference forces (ours,
inner cones) to 1e-4 (largest difference, relative to ``max(1 N, largest
force)``; interior-point solvers at their default settings agree to about
1e-5), except the exact-cone methods, whose objective
must lie between ours with the outer and with the inner cones (each bounds
the exact optimum) and whose equilibrium residual must be below the same
tolerance. Ours is itself checked against Clarabel at 1e-10 tolerances in
``tests/test_forces.py``, and here against DAQP (an active-set solver).
"""

from __future__ import annotations

import functools
import itertools
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import cvxpy as cp
import numpy as np
import qpsolvers
import scipy.optimize
import scipy.sparse as sp

from benchmarks import problems
from benchmarks.patching import patched
from benchmarks.report import (
    TIMING_HEADER,
    Rendered,
    Target,
    doc_body,
    format_time,
    measured_dict,
    measured_from_dict,
    table,
    timing_cells,
)
from benchmarks.timing import FULL, QUICK, Measured, Method, Repeats, time_methods
from statics import ContactForceSolver, Grasp, contact_forces
from statics.solvers import PiqpProblem, Primal, piqp_matrix, piqp_solver

TITLE = "1. Contact-force QP"

#: Largest force difference allowed, relative to max(1 N, largest reference force):
#: interior-point solvers at their default settings agree with ours to about 1e-5.
TOLERANCE = 1e-4

Solve = Callable[[np.ndarray], np.ndarray]
Factory = Callable[[Grasp, int], Solve]


def ours_single(grasp: Grasp, edges: int) -> Solve:
    """``statics.contact_forces``: the problem built and solved on each call."""
    return lambda w: contact_forces(grasp, w, edges=edges).forces


def ours_resolve(grasp: Grasp, edges: int) -> Solve:
    """``ContactForceSolver`` built once, re-solved per wrench."""
    solver = ContactForceSolver(grasp, edges=edges)
    return lambda w: solver.solve(w).forces


def normal_lower_bounds(grasp: Grasp) -> np.ndarray:
    """Variable lower bounds (m,): ``f_z >= 0``, the rest free."""
    lower = np.full(grasp.dim, -np.inf)
    for s, c in zip(grasp.slices, grasp.contacts):
        lower[s.start + c.model.normal_index] = 0.0
    return lower


def piqp_force_space(grasp: Grasp, edges: int, sparse: bool) -> Solve:
    """Bare PIQP on ours' problem (unknowns f, faces ``H f <= 0``), re-solved with ``update``."""
    G, H, m = grasp.grasp_map(), grasp.face_matrix(edges), grasp.dim
    solver = piqp_solver(sparse=sparse)  # ours' settings: eps 1e-9, quiet
    solver.setup(
        piqp_matrix(np.eye(m), sparse),
        np.zeros(m),
        piqp_matrix(G, sparse),
        np.zeros(6),
        piqp_matrix(H, sparse),
        None,
        np.zeros(H.shape[0]),
        normal_lower_bounds(grasp),
        np.full(m, np.inf),
    )

    def solve(w: np.ndarray) -> np.ndarray:
        solver.update(b=-w)
        solver.solve()
        return solver.result.x.copy()

    return solve


def piqp_lifted(grasp: Grasp, edges: int) -> Solve:
    """Bare sparse PIQP on the lifted variables ``(f, a)``: ``f = F a``, ``a >= 0``."""
    G, F, m = grasp.grasp_map(), grasp.span_matrix(edges), grasp.dim
    g = F.shape[1]
    P = sp.block_diag([sp.eye(m), sp.csc_matrix((g, g))], format="csc")
    A = sp.bmat([[G, None], [sp.eye(m), -F]], format="csc")
    solver = piqp_solver(sparse=True)
    lower = np.r_[np.full(m, -np.inf), np.zeros(g)]
    solver.setup(P, np.zeros(m + g), A, np.zeros(6 + m), None, None, None, lower, None)

    def solve(w: np.ndarray) -> np.ndarray:
        solver.update(b=np.r_[-w, np.zeros(m)])
        solver.solve()
        return solver.result.x[:m].copy()

    return solve


def cvxpy_problem(
    grasp: Grasp, edges: int, exact: bool, w: cp.Parameter | np.ndarray
) -> tuple[cp.Problem, cp.Variable]:
    """The min-norm problem in cvxpy: polyhedral faces, or the exact soft-finger cones."""
    f = cp.Variable(grasp.dim)
    constraints = [grasp.grasp_map() @ f == -w]
    if exact:
        mu = np.array([c.mu for c in grasp.contacts])
        gamma = np.array([c.gamma for c in grasp.contacts])
        per_contact = cp.reshape(f, (len(grasp), 4), order="C")  # rows [f_x, f_y, f_z, m_z]
        f_z = per_contact[:, 2]
        constraints += [
            cp.SOC(cp.multiply(mu, f_z), per_contact[:, :2], axis=1),
            cp.abs(per_contact[:, 3]) <= cp.multiply(gamma, f_z),
        ]
    else:
        lower = normal_lower_bounds(grasp)
        normal = np.flatnonzero(np.isfinite(lower))
        constraints += [grasp.face_matrix(edges) @ f <= 0, f[normal] >= 0]
    return cp.Problem(cp.Minimize(cp.sum_squares(f)), constraints), f


def solved_value(problem: cp.Problem, f: cp.Variable) -> np.ndarray:
    """``f`` after a Clarabel solve (cvxpy's defaults); an error unless optimal."""
    problem.solve(solver=cp.CLARABEL)
    if problem.status != cp.OPTIMAL:
        raise RuntimeError(f"cvxpy + Clarabel: {problem.status}")
    return np.array(f.value)


def cvxpy_resolve(grasp: Grasp, edges: int, exact: bool) -> Solve:
    """cvxpy + Clarabel, parametrized by the wrench: compiled once, re-solved per wrench."""
    w_param = cp.Parameter(6)
    problem, f = cvxpy_problem(grasp, edges, exact, w_param)

    def solve(w: np.ndarray) -> np.ndarray:
        w_param.value = w
        return solved_value(problem, f)

    return solve


def cvxpy_fresh(grasp: Grasp, edges: int, exact: bool) -> Solve:
    """cvxpy + Clarabel, the problem built and compiled on each call."""
    return lambda w: solved_value(*cvxpy_problem(grasp, edges, exact, w))


def qpsolvers_solve(grasp: Grasp, edges: int, solver: str) -> Solve:
    """``qpsolvers.solve_qp`` with a backend at its default settings (no re-solve API)."""
    G, H, m = grasp.grasp_map(), grasp.face_matrix(edges), grasp.dim
    P, q, h, lower = np.eye(m), np.zeros(m), np.zeros(H.shape[0]), normal_lower_bounds(grasp)

    def solve(w: np.ndarray) -> np.ndarray:
        x = qpsolvers.solve_qp(P, q, H, h, G, -w, lower, None, solver=solver)
        if x is None:
            raise RuntimeError(f"qpsolvers + {solver}: no solution")
        return x

    return solve


def scipy_slsqp(grasp: Grasp, edges: int) -> Solve:
    """The naive scipy approach: ``scipy.optimize.minimize(method="SLSQP")`` with the
    constraint Jacobians given and ``ftol`` 1e-10."""
    G, H, m = grasp.grasp_map(), grasp.face_matrix(edges), grasp.dim
    bounds = scipy.optimize.Bounds(normal_lower_bounds(grasp), np.inf)

    def solve(w: np.ndarray) -> np.ndarray:
        constraints = [
            {"type": "eq", "fun": lambda f: G @ f + w, "jac": lambda f: G},
            {"type": "ineq", "fun": lambda f: -(H @ f), "jac": lambda f: -H},
        ]
        result = scipy.optimize.minimize(
            lambda f: f @ f,
            np.zeros(m),
            jac=lambda f: 2.0 * f,
            method="SLSQP",
            bounds=bounds,
            constraints=constraints,
            options={"ftol": 1e-10, "maxiter": 1000},
        )
        if not result.success:
            raise RuntimeError(f"scipy SLSQP: {result.message}")
        return result.x

    return solve


OURS = "ours, re-solve"
OURS_SINGLE = "ours, single solve"
PIQP_DENSE = "PIQP dense, bare"
PIQP_SPARSE = "PIQP sparse, bare"
PIQP_LIFTED = "PIQP sparse lifted (f, a), bare"
CVXPY_RESOLVE = "cvxpy + Clarabel, re-solve"
CVXPY_FRESH = "cvxpy + Clarabel, built afresh"
CVXPY_SOC_RESOLVE = "cvxpy + Clarabel exact SOC, re-solve"
CVXPY_SOC_FRESH = "cvxpy + Clarabel exact SOC, built afresh"
QPSOLVERS_PIQP = "qpsolvers + PIQP"
QPSOLVERS_DAQP = "qpsolvers + DAQP"
SCIPY = "scipy SLSQP"

#: Every method: name -> (factory, solves the exact cones).
METHODS: dict[str, tuple[Factory, bool]] = {
    OURS: (ours_resolve, False),
    OURS_SINGLE: (ours_single, False),
    PIQP_DENSE: (functools.partial(piqp_force_space, sparse=False), False),
    PIQP_SPARSE: (functools.partial(piqp_force_space, sparse=True), False),
    PIQP_LIFTED: (piqp_lifted, False),
    CVXPY_RESOLVE: (functools.partial(cvxpy_resolve, exact=False), False),
    CVXPY_FRESH: (functools.partial(cvxpy_fresh, exact=False), False),
    CVXPY_SOC_RESOLVE: (functools.partial(cvxpy_resolve, exact=True), True),
    CVXPY_SOC_FRESH: (functools.partial(cvxpy_fresh, exact=True), True),
    QPSOLVERS_PIQP: (functools.partial(qpsolvers_solve, solver="piqp"), False),
    QPSOLVERS_DAQP: (functools.partial(qpsolvers_solve, solver="daqp"), False),
    SCIPY: (scipy_slsqp, False),
}
#: Methods that build the problem on every call (compared with ours' single solve).
SINGLE_SOLVES = {OURS_SINGLE, CVXPY_FRESH, CVXPY_SOC_FRESH, QPSOLVERS_PIQP, QPSOLVERS_DAQP, SCIPY}


@dataclass(frozen=True)
class Reference:
    """Ours' forces with the inner cones, and objective with the outer cones, per wrench."""

    wrenches: np.ndarray
    grasp_map: np.ndarray
    forces: list[np.ndarray]
    outer_values: list[float]

    @classmethod
    def solve(cls, grasp: Grasp, edges: int, wrenches: np.ndarray) -> Reference:
        """Solve every wrench with both cones; an error if one is not held."""
        inner = ContactForceSolver(grasp, cone="inner", edges=edges).solve_many(wrenches)
        outer = ContactForceSolver(grasp, cone="outer", edges=edges).solve_many(wrenches)
        if not (inner.optimal.all() and outer.optimal.all()):
            raise RuntimeError(f"a benchmark wrench is not held by {len(grasp)} contacts")
        return cls(
            wrenches,
            grasp.grasp_map(),
            list(inner.forces),
            [f @ f for f in outer.forces],
        )

    def force_error(self, f: np.ndarray, i: int) -> float:
        """Largest force difference from the reference, relative to max(1 N, largest force)."""
        want = self.forces[i]
        return float(np.max(np.abs(f - want)) / max(1.0, np.max(np.abs(want))))

    def exact_cone_error(self, f: np.ndarray, i: int) -> float:
        """How far ``f . f`` falls outside [outer optimum, inner optimum] (relative), or the
        equilibrium residual (relative to max(1 N, largest force)), whichever is larger."""
        value, inner = f @ f, self.forces[i] @ self.forces[i]
        outside = max(0.0, self.outer_values[i] - value, value - inner) / inner
        residual = np.max(np.abs(self.grasp_map @ f + self.wrenches[i]))
        return float(max(outside, residual / max(1.0, np.max(np.abs(f)))))


@dataclass(frozen=True)
class SizeResult:
    """All methods measured on one grasp size."""

    contacts: int
    edges: int
    sparse: bool
    measured: list[Measured]

    def median(self, name: str) -> float:
        """Median time [s] of the method called ``name``."""
        return next(m.timing.median for m in self.measured if m.name == name)

    @property
    def bare(self) -> str:
        """The bare PIQP method solving ours' formulation (dense or sparse, chosen by size)."""
        return PIQP_SPARSE if self.sparse else PIQP_DENSE

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready size, ours' formulation and every method's timing."""
        return {
            "contacts": self.contacts,
            "edges": self.edges,
            "ours_sparse": self.sparse,
            "methods": [measured_dict(m) for m in self.measured],
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> SizeResult:
        """The result that :meth:`as_dict` wrote."""
        measured = [measured_from_dict(m) for m in data["methods"]]
        return cls(data["contacts"], data["edges"], data["ours_sparse"], measured)

    def fastest_other(self) -> Measured:
        """The fastest method that is not ours."""
        others = [m for m in self.measured if m.name not in (OURS, OURS_SINGLE)]
        return min(others, key=lambda m: m.timing.median)


def measure_size(
    contacts: int, edges: int, names: Sequence[str], wrench_count: int, repeats: Repeats
) -> SizeResult:
    """Check, then time, the named methods on k soft fingers with n-edge cones."""
    grasp = problems.soft_grasp(contacts)
    W = problems.wrenches(wrench_count, seed=contacts * 100 + edges)
    reference = Reference.solve(grasp, edges, W)
    methods = []
    for name in names:
        factory, exact = METHODS[name]
        error = reference.exact_cone_error if exact else reference.force_error
        methods.append(Method(name, factory(grasp, edges), error))
    sparse = ContactForceSolver(grasp, edges=edges).sparse
    label = f"{contacts} x {edges}: "
    return SizeResult(contacts, edges, sparse, time_methods(methods, W, TOLERANCE, repeats, label))


def ratio(value: float, baseline: float) -> str:
    """``value / baseline`` as ``1.23x`` or ``12.3x``."""
    r = value / baseline
    return f"{r:.2f}x" if r < 10 else f"{r:.1f}x"


def size_table(result: SizeResult) -> str:
    """One row per method: timings, answer error and ratios to ours (single and re-solve)."""
    ours, single = result.median(OURS), result.median(OURS_SINGLE)
    rows = [
        [
            m.name,
            *timing_cells(m),
            ratio(m.timing.median, single if m.name in SINGLE_SOLVES else ours),
        ]
        for m in result.measured
    ]
    return table(["method", *TIMING_HEADER, "/ ours"], rows)


def summary_table(results: Sequence[SizeResult]) -> str:
    """Key numbers per size: ours against bare PIQP, the fastest other method and cvxpy."""
    rows = []
    for r in results:
        ours, fastest = r.median(OURS), r.fastest_other()
        rows.append(
            [
                f"{r.contacts} x {r.edges}",
                "sparse" if r.sparse else "dense",
                format_time(ours),
                ratio(ours, r.median(r.bare)),
                f"{fastest.name} ({format_time(fastest.timing.median)})",
                ratio(ours, fastest.timing.median),
                ratio(r.median(CVXPY_RESOLVE), ours),
            ]
        )
    header = [
        "k x n",
        "ours' form",
        "ours re-solve",
        "ours / bare PIQP",
        "fastest other",
        "ours / fastest",
        "cvxpy re-solve / ours",
    ]
    return table(header, rows)


def python_work(grasp: Grasp, edges: int, calls: int = 2000, rounds: int = 15) -> float:
    """Median time [s] of ours' re-solve with PIQP's call answered from a stored result:
    the Python work around the solver alone, without its effect on PIQP's caches.

    ``PiqpProblem.resolve`` (the solver layer's re-solve) is replaced while it is timed
    by one that hands back the answer it gave to the first solve of the same wrench.
    """
    solver = ContactForceSolver(grasp, edges=edges)
    w = problems.wrenches(1, seed=5)[0]
    stored: list[Primal] = []

    def storing(resolve: Callable[..., Primal]) -> Callable[..., Primal]:
        def first(problem: PiqpProblem, **data: Any) -> Primal:
            stored.append(resolve(problem, **data))
            return stored[0]

        return first

    with patched(PiqpProblem, "resolve", storing):
        solver.solve(w)
    times = []
    with patched(PiqpProblem, "resolve", lambda _: lambda problem, **data: stored[0]):
        for _ in range(rounds):
            start = time.perf_counter()
            for _ in range(calls):
                solver.solve(w)
            times.append((time.perf_counter() - start) / calls)
    return float(np.median(times))


def targets(results: Sequence[SizeResult], alone: float | None) -> list[Target]:
    """The issue's contact-force targets, for the sizes measured (``alone``: the Python
    work around the solver at 4 x 8 [s], :func:`python_work`)."""
    found = []
    by_size = {(r.contacts, r.edges): r for r in results}
    if (4, 8) in by_size and alone is not None:
        r = by_size[4, 8]
        ours, bare, cvxpy = r.median(OURS), r.median(r.bare), r.median(CVXPY_RESOLVE)
        daqp = r.median(QPSOLVERS_DAQP)
        found += [
            Target.at_least(
                "4 x 8 re-solve: cvxpy + Clarabel re-solve / ours",
                cvxpy / ours,
                20,
                f"bare PIQP is {cvxpy / bare:.1f}x faster than cvxpy; qpsolvers + DAQP (active "
                f"set, built afresh) takes {daqp / ours:.2f}x ours' time",
            ),
            Target.at_most(
                f"4 x 8 re-solve: ours / {r.bare}",
                ours / bare,
                1.5,
                f"ours adds {format_time(ours - bare)} per solve",
            ),
            Target(
                "4 x 8 re-solve: Python work around the solver (PIQP's call answered "
                "from a stored result)",
                "<= 5 us",
                format_time(alone),
                alone <= 5e-6,
                f"ours - bare PIQP (medians, which also count the work's effect on "
                f"PIQP's caches and the load): {format_time(ours - bare)}",
            ),
        ]
    if (16, 32) in by_size:
        r = by_size[16, 32]
        fastest = r.fastest_other()
        found.append(
            Target.at_most(
                "16 x 32 re-solve: ours / fastest other method",
                r.median(OURS) / fastest.timing.median,
                2,
                f"fastest: {fastest.name}; ours uses PIQP's "
                f"{'sparse' if r.sparse else 'dense'} interface there",
            )
        )
    return found


def measure(quick: bool) -> dict[str, Any]:
    """Every method on every size (quick: two small sizes, three wrenches), and the Python
    work around the solver at 4 x 8."""
    repeats = QUICK if quick else FULL
    sizes = [(2, 4), (4, 8)] if quick else list(itertools.product((2, 3, 4, 8, 16), (4, 8, 16, 32)))
    results = [measure_size(k, n, list(METHODS), 3 if quick else 8, repeats) for k, n in sizes]
    return {
        "tolerance": TOLERANCE,
        "sizes": [r.as_dict() for r in results],
        "python_work_s": python_work(problems.soft_grasp(4), 8),
    }


def render(data: Mapping[str, Any]) -> Rendered:
    """The summary, a table per size, the targets."""
    results = [SizeResult.from_dict(size) for size in data["sizes"]]
    sections = [
        f"### {r.contacts} soft fingers, {r.edges} edges\n\n{size_table(r)}" for r in results
    ]
    text = "\n".join(
        [
            doc_body(__doc__),
            f"Times are per solve. `/ ours` divides by ours' single solve for methods that build "
            f"the problem on each call, by ours' re-solve otherwise. `error`: the answer check "
            f"(tolerance {data['tolerance']:.0e}).\n",
            "### Summary\n",
            summary_table(results),
            *sections,
        ]
    )
    return Rendered(text, targets(results, data["python_work_s"]))
