"""Certified optimal vertices of LPs of one shape, re-used from one problem to the next.

The family: LPs ``min c^T x  s.t.  A x = b,  C x <= d`` with ``x`` (n,), ``A``
(p, n) and ``C`` (r, n), whose data all change from one problem to the next
(a sweep: the torque map ``T(q)`` is in ``C``) but whose optimal *active
sets* repeat. An active set R (rows of ``C`` held with equality) is a
certificate of a problem when, with ``K = [A; C_B]`` for n - p rows B of R:

- the vertex ``x = K^-1 [b; d_B]`` meets every row, ``C x <= d``, and the
  rows of R with equality (to the tolerance);
- some multipliers ``mu_R > 0`` (strictly) and ``lambda`` solve
  ``c + A^T lambda + C_R^T mu_R = 0``.

These are the LP optimality conditions (Nocedal and Wright 2006, "Numerical
Optimization", thm. 13.1), so x is optimal; it is moreover the *unique*
optimum, because complementarity with ``mu_R > 0`` holds every optimum on
every row of R, and ``[A; C_R]`` (which contains K) has rank n. A
degenerate vertex (more rows of R than n - p, as at an unloaded contact,
whose every cone face is active) is certified all the same: ``mu_R`` is
looked for among all the solutions of the dual equations, as the one
nearest to the multipliers ``mu0`` of the problem the set was learned from
relative to their size (least ``|D^-1 (mu_R - mu0)|`` with ``D = diag(mu0)``,
an affine-scaling step: one (n + p) x (n + p) solve).

A unique optimum is the same point whichever method finds it, so a
certified vertex equals the optimum of an interior-point solver to that
solver's accuracy, and equals the vertex certified from another set of the
same problem to rounding. Problems that no kept set certifies (a new active
set, a non-unique optimum, no optimum) go to the solver, whose optimum
(``x`` and the multipliers ``z`` of ``C x <= d``) teaches the cache its set
(:meth:`VertexCache.solve`: the certified re-solve loop of
:mod:`statics.solvers.family`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.linalg.lapack

from statics.solvers import dense
from statics.solvers.family import solve_certified

#: Relative tolerance of every optimality condition (scaled per row by
#: ``1 + |d_i| + |C_i| |x|``, and for the duals by ``1 + |c|``).
VERTEX_TOLERANCE = 1e-9
#: Multipliers below this fraction of the largest are not taken as strictly positive.
POSITIVE_MULTIPLIER = 1e-9
#: Pivots of the basis' QR below this fraction of the first: the rows fix no vertex.
BASIS_PIVOT_TOLERANCE = 1e-9
#: The smallest first pivot the fraction is taken of (rows that are all zero fix nothing).
PIVOT_FLOOR = 1e-300
#: Active sets kept per family (the one with fewest hits leaves first).
VERTEX_CAPACITY = 128


@dataclass(frozen=True)
class LpBatch:
    """N LPs of the family: ``min c^T x  s.t.  A_i x = b_i,  C_i x <= d_i``.

    ``c`` (n,) is shared; ``A`` (N, p, n), ``b`` (N, p), ``C`` (N, r, n), ``d`` (N, r).
    """

    c: np.ndarray
    A: np.ndarray
    b: np.ndarray
    C: np.ndarray
    d: np.ndarray

    def __len__(self) -> int:
        return len(self.b)

    def take(self, index: np.ndarray) -> LpBatch:
        """The problems ``index``."""
        return LpBatch(self.c, self.A[index], self.b[index], self.C[index], self.d[index])


#: What a solver returns for one problem: ``x`` and the multipliers ``z`` of ``C x <= d``.
LpOptimum = tuple[np.ndarray, np.ndarray]


@dataclass
class _Set:
    """An active set: its rows R, the n - p of them that fix the vertex, the
    multipliers ``mu_R`` of the problem it was learned from, and its hits."""

    rows: np.ndarray
    basis: np.ndarray
    mu: np.ndarray
    hits: int = 0


def _solve(M: np.ndarray, rhs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``M_i^-1 rhs_i`` for each i, and which M_i were nonsingular (the others give 0)."""
    ok = np.ones(len(M), dtype=bool)
    if len(M) == 1:  # numpy's stacked solve costs more for one matrix
        x = dense.solve(M[0], rhs[0])
        ok[0] = x is not None
        return (np.zeros(rhs.shape) if x is None else x[None]), ok
    try:
        return np.linalg.solve(M, rhs[..., None])[..., 0], ok
    except np.linalg.LinAlgError:
        out = np.zeros(rhs.shape)
        for i in range(len(M)):
            x = dense.solve(M[i], rhs[i])
            ok[i] = x is not None
            if x is not None:
                out[i] = x
        return out, ok


def _scale(lps: LpBatch) -> tuple[np.ndarray, np.ndarray]:
    """``1 + |d|`` and the 1-norms of the rows of C (N, r) each."""
    return 1.0 + np.abs(lps.d), np.abs(lps.C) @ np.ones(lps.C.shape[2])


def _certify(
    lps: LpBatch, s: _Set, index: np.ndarray, scale: tuple[np.ndarray, np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    """Which problems ``index`` the set certifies, and their vertices (len(index), n)
    (the module's conditions). ``scale`` is ``(1 + |d|, |C_i|_1)`` (N, r) each, which
    scale the tolerances of the rows: ``1 + |d_i| + |C_i|_1 |x|_inf``."""
    if len(index) == len(lps):  # every problem: no copies
        A, b, C, d, d_scale, C_scale = lps.A, lps.b, lps.C, lps.d, *scale
    else:
        A, b, C, d = lps.A[index], lps.b[index], lps.C[index], lps.d[index]
        d_scale, C_scale = scale[0][index], scale[1][index]
    K = np.concatenate((A, C[:, s.basis]), axis=1)
    x, ok = _solve(K, np.concatenate((b, d[:, s.basis]), axis=1))
    slack = d - (C @ x[..., None])[..., 0]
    tol = d_scale + C_scale * np.abs(x).max(axis=1)[:, None]
    tol *= VERTEX_TOLERANCE
    ok &= (slack >= -tol).all(axis=1)
    ok &= (np.abs(slack[:, s.rows]) <= tol[:, s.rows]).all(axis=1)
    if not ok.any():
        return ok, x
    feasible = np.flatnonzero(ok)
    A, C_R = A[feasible], C[feasible][:, s.rows]
    # The multipliers nearest to the set's, relative to their size, that solve
    # c + A^T lam + C_R^T mu = 0: mu = mu0 + D^2 C_R v (D = diag(mu0)), A v = 0, from
    # [C_R^T D^2 C_R  A^T; A  0] [v; lam] = [-(c + C_R^T mu0); 0].
    C_Rt, At = np.swapaxes(C_R, 1, 2), np.swapaxes(A, 1, 2)
    m, p, n = A.shape
    M = np.zeros((m, n + p, n + p))
    M[:, :n, :n] = C_Rt @ (s.mu[:, None] ** 2 * C_R)
    M[:, :n, n:] = At
    M[:, n:, :n] = A
    rhs = np.zeros((m, n + p))
    rhs[:, :n] = -(lps.c + C_Rt @ s.mu)
    u, solved = _solve(M, rhs)
    lam = u[:, n:]
    mu = s.mu + s.mu**2 * (C_R @ u[:, :n, None])[..., 0]
    residual = lps.c + (At @ lam[..., None])[..., 0] + (C_Rt @ mu[..., None])[..., 0]
    dual_tol = VERTEX_TOLERANCE * (1.0 + float(np.abs(lps.c).max()))
    dual = solved & (np.abs(residual).max(axis=1) <= dual_tol)
    dual &= mu.min(axis=1) > POSITIVE_MULTIPLIER * np.maximum(mu.max(axis=1), 0.0)
    ok[feasible] = dual
    return ok, x


def _basis(A: np.ndarray, C_R: np.ndarray, weights: np.ndarray) -> np.ndarray | None:
    """n - p rows of ``C_R`` (indices into it) that complete ``A`` to a nonsingular
    matrix, the rows of largest ``weights`` times their part outside the rows of ``A``
    first (a pivoted QR); None if ``[A; C_R]`` has rank < n."""
    p, n = A.shape
    outside = C_R  # the rows' parts orthogonal to the rows of A:
    if p:  # C_R (I - A^T (A A^T)^-1 A), A of full row rank (else no vertex)
        projection = dense.solve(A @ A.T, A)
        if projection is None:
            return None
        outside = C_R - (C_R @ A.T) @ projection
    # LAPACK's pivoted QR itself (scipy.linalg.qr adds a workspace query and checks).
    R, pivots, _, _, info = scipy.linalg.lapack.dgeqp3((weights[:, None] * outside).T)
    diagonal = np.abs(np.diag(R))
    if info != 0 or len(diagonal) < n - p:
        return None
    if diagonal[n - p - 1] <= BASIS_PIVOT_TOLERANCE * max(diagonal[0], PIVOT_FLOOR):
        return None
    return pivots[: n - p] - 1  # LAPACK's pivots count from 1


class VertexCache:
    """The certified active sets of one LP family (the module), most hits first.

    Args:
        capacity: most sets kept (0: learn-and-certify only, keep nothing).
    """

    def __init__(self, capacity: int = VERTEX_CAPACITY) -> None:
        self.capacity = capacity
        self._sets: dict[bytes, _Set] = {}

    def __len__(self) -> int:
        return len(self._sets)

    def certify(self, lps: LpBatch) -> tuple[np.ndarray, np.ndarray]:
        """Which problems a kept set certifies (N,) and their unique optima (N, n)
        (zero rows for the others): the sets with most hits are tried first."""
        ok, x = self._kept(lps, np.arange(len(lps)), _scale(lps))
        X = np.zeros((len(lps), len(lps.c)))
        X[ok] = x
        return ok, X

    def _kept(
        self, lps: LpBatch, index: np.ndarray, scale: tuple[np.ndarray, np.ndarray]
    ) -> tuple[np.ndarray, np.ndarray]:
        """The kept sets, most hits first, tried on the problems ``index`` (count,) of
        ``lps`` (``scale``: :func:`_scale` of ``lps``): a mask over ``index`` of the
        certified ones and their optima (certified, n)."""
        done, X = np.zeros(len(index), dtype=bool), np.zeros((len(index), len(lps.c)))
        for s in sorted(self._sets.values(), key=lambda s: -s.hits):
            pending = np.flatnonzero(~done)
            if not pending.size:
                break
            ok, x = _certify(lps, s, index[pending], scale)
            done[pending[ok]] = True
            X[pending[ok]] = x[ok]
            s.hits += int(ok.sum())
        return done, X[done]

    def learn(self, lp: LpBatch, x: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, _Set] | None:
        """The exact vertex of a solver's optimum ``x`` of the one problem ``lp``
        (multipliers ``z`` of ``C x <= d``) and its active
        set, if the set certifies it, else None; a certifying set is kept (the fewest
        hits leave first). A row is active when its multiplier exceeds its slack."""
        A, C = lp.A[0], lp.C[0]
        slack = lp.d[0] - C @ x
        rows = np.flatnonzero((z > slack) & (z > 0.0))
        if rows.size < A.shape[1] - A.shape[0]:
            return None
        local = _basis(A, C[rows], z[rows])
        if local is None:
            return None
        s = _Set(rows, rows[local], z[rows].copy(), hits=1)
        ok, vertex = _certify(lp, s, np.zeros(1, dtype=int), _scale(lp))
        if not ok[0]:
            return None
        if self.capacity > 0:
            key = rows.tobytes()
            if len(self._sets) >= self.capacity and key not in self._sets:
                del self._sets[min(self._sets, key=lambda k: self._sets[k].hits)]
            self._sets[key] = s
        return vertex[0], s

    def solve(
        self, lps: LpBatch, solve_one: Callable[[int], LpOptimum | None]
    ) -> tuple[np.ndarray, np.ndarray]:
        """Every problem of ``lps`` by the certified re-solve loop
        (:func:`statics.solvers.family.solve_certified`): the kept sets first, then, in
        order, each remaining one by ``solve_one(i)`` (the solver's ``(x, z)``, or None
        without an optimum), whose set is learned, replaces the solver's answer with its
        exact vertex where it certifies it, and is probed on the problems still remaining.
        Returns which problems have a certified vertex (N,) and the vertices (N, n) (zero
        rows for the others, whose answers are the solver's)."""
        return solve_certified(_Lps(self, lps), len(lps), solve_one, polish=True)


class _Lps:
    """The problems of ``lps``: the :class:`CertifiedFamily` of :meth:`VertexCache.solve`."""

    def __init__(self, cache: VertexCache, lps: LpBatch) -> None:
        self.cache, self.lps, self.scale = cache, lps, _scale(lps)

    @property
    def dim(self) -> int:
        return len(self.lps.c)

    def certify_kept(self, index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self.cache._kept(self.lps, index, self.scale)

    def learn(self, i: int, optimum: LpOptimum) -> tuple[_Set, np.ndarray] | None:
        learned = self.cache.learn(self.lps.take(np.array([i])), *optimum)
        return None if learned is None else (learned[1], learned[0])

    def certify(self, learned: _Set, index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        ok, x = _certify(self.lps, learned, index, self.scale)
        learned.hits += int(ok.sum())
        return ok, x[ok]
