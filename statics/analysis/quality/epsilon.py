"""The Ferrari-Canny epsilon of wrench sets, L1 and Linf, by the expanding-polytope search.

Epsilon [N per N of normal force] is the radius of the largest ball centred at the
origin inside a wrench set built from the primitive wrenches ``w_ij`` (contact i, cone
edge j, each with unit normal force, torques divided by a characteristic length):

- L1: ``conv(union_i {w_ij})``, the wrenches of contact forces whose normal
  forces sum to 1 N. Epsilon is its smallest facet offset. Zero exactly when
  the grasp is not in force closure.
- Linf: the Minkowski sum ``P = sum_i conv({0} u {w_ij}_j)``, the wrenches of
  contact forces with at most 1 N of normal force at every contact (each
  contact's truncated cone ``{f in FC_i : f_z <= 1}`` is the hull of the origin
  and its unit edges). Zero exactly when the grasp is not in force closure,
  and ``eps_L1 <= eps_Linf <= k eps_L1``. (Requiring exactly 1 N at every
  contact instead would give 0 for any grasp whose balance needs unequal
  normal forces, the box grasp and every antipodal grasp among them.)

Both are the inradius of :func:`~statics.analysis.quality.search.inradius_search` on
the support function ``h(u) = sum_i max(0, max_j u . w_ij)`` (O(k g) per direction;
L1 is the case of one summand, the union, without the origin: the oracles
:class:`~statics.analysis.quality.search.PointSet` and
:class:`~statics.analysis.quality.search.MinkowskiSum`), which never enumerates the
``g^k`` sums of Linf: the vertices of P are polynomial in k, O(m^5) in 6-D for m
pairwise non-parallel edge directions of the summands, m <= k (n + 1) for n-edge
cones (Gritzmann and Sturmfels, 1993). The search starts from the support points along
the 7 :func:`~statics.analysis.quality.search.simplex_directions` of R^6 (fewer hull
facets to grow than from the 12 coordinate directions +-e_i), and an epsilon at or
below EPSILON_TOLERANCE is 0.0 with the status ORIGIN_NOT_INTERIOR.

:func:`l1_epsilons` first settles, for SEARCH_BLOCK wrench sets at a time, what needs
no hull: the ranks (SVD); a proof that the origin is not strictly inside ``conv(W)``
from Frank-Wolfe steps (:func:`separated`); and the support points along the simplex
directions, whose span also rules out a flat set. The search then runs on the others
only. Where numba imports (:func:`search_is_compiled`, the ``fast`` extra) it runs
compiled, :mod:`statics.analysis.quality.compiled`: the same search on a hull kept by
beneath-beyond insertion (qhull's per-call overhead dominates hulls this small), for
all of a block's searched sets in one call. A set on which the compiled hull is
doubtful (its status FAILED: a facet degenerate or beyond tolerance, new facets that
do not close the surface, a start thinner than HULL_TOLERANCE) is searched on qhull's
hulls, so both give the same statuses and epsilons; :attr:`Epsilon.search` says which
search answered.
"""

from __future__ import annotations

import functools
from collections.abc import Iterator
from types import ModuleType

import numpy as np
import numpy.typing as npt

from statics.analysis.quality.results import Epsilon, EpsilonSearch, QualityStatus
from statics.analysis.quality.search import (
    EPA_BATCH,
    EPSILON_TOLERANCE,
    HULL_TOLERANCE,
    InradiusSearch,
    MinkowskiSum,
    PointSet,
    SearchStatus,
    complete_vertices,
    inradius_search,
    simplex_directions,
)
from statics.exceptions import InvalidValueError, MissingDependencyError
from statics.solvers import RANK_TOLERANCE, numerical_rank
from statics.validation import as_array, as_int

#: Frank-Wolfe steps of evaluate_grasps' search for a direction that proves no force closure.
SEPARATION_ITERATIONS = 100
#: l1_epsilons settles ranks, separations and search starts of this many sets at a time.
SEARCH_BLOCK = 256

#: The search starts from the support points along these directions.
_START = simplex_directions(6)


@functools.cache
def _compiled() -> ModuleType | None:
    """:mod:`statics.analysis.quality.compiled`, imported on the first search (numba is
    slow to import); None where numba (the `fast` extra) does not import."""
    try:
        from statics.analysis.quality import compiled
    except ImportError:
        return None
    return compiled


def search_is_compiled() -> bool:
    """Whether the L1 search (ferrari_canny, evaluate_grasps) runs compiled: numba imports."""
    return _compiled() is not None


def separated(points: npt.ArrayLike, iterations: int) -> np.ndarray:
    """Which wrench sets ``conv(points[n])`` (m, g, 6) are proven not to hold the origin
    strictly inside (m,) after ``iterations`` steps.

    Frank-Wolfe steps toward the point x of the set closest to the origin (Gilbert's
    algorithm): ``x <- x + t (w_j - x)``, ``j = argmin_j w_j . x``, t minimising |x|,
    run on the products ``w_j . x`` (updated through the Gram matrix ``w_i . w_j``).
    An iterate is a proof when ``u = -x / |x|`` separates:
    ``h(u) = -min_j w_j . x / |x| <= EPSILON_TOLERANCE``, checked again on the
    products of x itself (the updated ones carry round-off). A set not proven may
    still not hold the origin.
    """
    points = as_array("points", points, (None, None, 6))
    iterations = as_int("iterations", iterations, 0)
    rows = np.arange(len(points))
    gram = points @ points.transpose(0, 2, 1)  # (m, g, g)
    squares = np.einsum("mjj->mj", gram)  # |w_j|^2
    x = points.mean(axis=1)
    dots = gram.mean(axis=2)  # w_j . x
    xx = dots.mean(axis=1)  # |x|^2
    witness, proven = np.zeros_like(x), np.zeros(len(points), dtype=bool)
    for _ in range(iterations):
        j = dots.argmin(axis=1)
        low = dots[rows, j]
        new = ~proven & (xx > 0.0) & (low >= -EPSILON_TOLERANCE * np.sqrt(np.maximum(xx, 0.0)))
        witness[new] = x[new]
        proven |= new
        gap = low - xx  # (w_j - x) . x
        span = squares[rows, j] - 2.0 * low + xx  # |w_j - x|^2
        t = np.clip(-gap / np.where(span > 0.0, span, 1.0), 0.0, 1.0)
        dots = (1.0 - t)[:, None] * dots + t[:, None] * gram[rows, j]
        xx = xx + t * (2.0 * gap + t * span)
        x = x + t[:, None] * (points[rows, j] - x)
    norm = np.sqrt(np.einsum("mi,mi->m", witness, witness))
    lowest = np.einsum("mgi,mi->mg", points, witness).min(axis=1)
    return proven & (norm > 0.0) & (lowest >= -EPSILON_TOLERANCE * norm)


def l1_epsilons(
    W: npt.ArrayLike, iterations: int = SEPARATION_ITERATIONS, compiled: bool | None = None
) -> Iterator[Epsilon]:
    """The L1 epsilon of ``conv(columns of W[n])`` for each of the n wrench sets W
    (n, 6, g), torques scaled, in order (module docstring).

    Args:
        W: the primitive wrenches of n grasps, torques divided by their lengths.
        iterations: Frank-Wolfe steps of :func:`separated` before any search (0: none).
        compiled: run the search compiled (True, which needs numba), on qhull's hulls
            (False), or compiled where numba imports (None).

    Raises:
        MissingDependencyError: ``compiled=True`` without numba (the ``fast`` extra).
    """
    W = as_array("W", W, (None, 6, None))
    iterations = as_int("iterations", iterations, 0)
    if compiled is None:
        compiled = search_is_compiled()
    elif not isinstance(compiled, (bool, np.bool_)):
        raise InvalidValueError("compiled", compiled, "True, False or None")
    if compiled and not search_is_compiled():
        raise MissingDependencyError("numba", "fast")
    return _l1_blocks(W, iterations, bool(compiled))


def _l1_blocks(W: np.ndarray, iterations: int, compiled: bool) -> Iterator[Epsilon]:
    for start in range(0, len(W), SEARCH_BLOCK):
        yield from _l1_block(W[start : start + SEARCH_BLOCK], iterations, compiled)


def _ranks(s: np.ndarray) -> np.ndarray:
    """The numerical rank of each row of singular values ``s`` (n, r), descending."""
    return (s > RANK_TOLERANCE * s[:, :1]).sum(axis=1)


def _l1_block(W: np.ndarray, iterations: int, compiled: bool) -> Iterator[Epsilon]:
    """:func:`l1_epsilons` of one block. For all its sets at once: ranks, ``iterations``
    steps of :func:`separated`, the support points along ``_START`` and whether they
    span R^6 (if they do, the set is not flat); then, for each set still undecided, the
    search: compiled, for all of them at once, if ``compiled``; on qhull's hulls where
    not, or where the compiled search failed.
    """
    n = len(W)
    rank = _ranks(np.linalg.svd(W, compute_uv=False))
    points = W.transpose(0, 2, 1)
    proven = np.zeros(n, dtype=bool)
    full = np.flatnonzero(rank == 6)
    proven[full] = separated(points[full], iterations)
    undecided = np.flatnonzero((rank == 6) & ~proven)
    start = np.zeros((n, len(_START)), dtype=int)
    start[undecided] = np.einsum("qi,nig->nqg", _START, W[undecided]).argmax(axis=2)
    corners = np.take_along_axis(points[undecided], start[undecided, :, None], axis=1)
    spans = np.zeros(n, dtype=bool)
    edges = corners[:, 1:] - corners[:, :1]
    spans[undecided] = _ranks(np.linalg.svd(edges, compute_uv=False)) == 6
    rest = undecided[~spans[undecided]]
    flat = np.zeros(n, dtype=bool)
    flat[rest] = _ranks(np.linalg.svd(W[rest] - W[rest, :, :1], compute_uv=False)) < 6
    searched = undecided[~flat[undecided]]
    fast = _compiled_search(points, start, spans, searched) if compiled else {}
    for i, r in enumerate(rank.tolist()):
        if r < 6:
            yield Epsilon(0.0, QualityStatus.RANK_DEFICIENT, r, 0, "", EpsilonSearch.NONE)
        elif proven[i] or flat[i]:
            yield Epsilon(0.0, QualityStatus.ORIGIN_NOT_INTERIOR, r, 0, "", EpsilonSearch.NONE)
        elif i in fast:
            yield fast[i]
        else:
            found = PointSet(points[i])
            search = inradius_search(found, found.new_points(start[i]))
            yield _epsilon(search, r, EpsilonSearch.QHULL)


def _compiled_search(
    points: np.ndarray, start: np.ndarray, spans: np.ndarray, sets: np.ndarray
) -> dict[int, Epsilon]:
    """The compiled search of the wrench sets ``points[i]`` (n, g, 6) of ``sets`` (rank 6,
    not flat) from the support points ``start[i]`` (n, 7): at once where those span R^6
    (``spans``), else one by one from them and those that
    :func:`~statics.analysis.quality.search.complete_vertices` adds. Results by set,
    except where the search failed."""
    compiled = _compiled()
    if compiled is None:
        raise MissingDependencyError("numba", "fast")
    status = {
        compiled.OK: QualityStatus.OK,
        compiled.NOT_INTERIOR: QualityStatus.ORIGIN_NOT_INTERIOR,
    }
    at_once = sets[spans[sets]]
    values, codes, facets = compiled.search_many(
        np.ascontiguousarray(points[at_once]),
        start[at_once],
        EPA_BATCH,
        EPSILON_TOLERANCE,
        HULL_TOLERANCE,
    )
    outcomes = list(zip(at_once.tolist(), values.tolist(), codes.tolist(), facets.tolist()))
    for i in sets[~spans[sets]].tolist():
        found = PointSet(points[i])
        complete_vertices(found, found.new_points(start[i]))
        value, code, count = compiled.search(
            np.ascontiguousarray(points[i]),
            np.flatnonzero(found.found),
            EPA_BATCH,
            EPSILON_TOLERANCE,
            HULL_TOLERANCE,
        )
        outcomes.append((i, value, code, count))
    return {
        i: Epsilon(value, status[code], 6, count, "", EpsilonSearch.COMPILED)
        for i, value, code, count in outcomes
        if code != compiled.FAILED
    }


def _epsilon(search: InradiusSearch, rank: int, kind: EpsilonSearch) -> Epsilon:
    """The epsilon of a search's bounds: 0.0 unless above EPSILON_TOLERANCE."""
    if search.status is SearchStatus.QHULL_ERROR:
        return Epsilon(0.0, QualityStatus.QHULL_ERROR, rank, 0, search.message, kind)
    value = min(search.lower, search.upper)
    if value <= EPSILON_TOLERANCE:
        return Epsilon(0.0, QualityStatus.ORIGIN_NOT_INTERIOR, rank, search.facets, "", kind)
    return Epsilon(value, QualityStatus.OK, rank, search.facets, "", kind)


def linf_epsilon(blocks: npt.ArrayLike) -> Epsilon:
    """The Linf epsilon of the Minkowski sum P of ``conv(blocks[i])`` (k, g, 6): each
    contact's wrenches and the origin, torques scaled (module docstring)."""
    blocks = as_array("blocks", blocks, (None, None, 6))
    rank = numerical_rank(blocks.reshape(-1, 6))
    if rank < 6:
        return Epsilon(0.0, QualityStatus.RANK_DEFICIENT, rank, 0, "", EpsilonSearch.NONE)
    if numerical_rank((blocks - blocks[:, :1]).reshape(-1, 6)) < 6:  # P is flat
        return Epsilon(0.0, QualityStatus.ORIGIN_NOT_INTERIOR, rank, 0, "", EpsilonSearch.NONE)
    found = MinkowskiSum(blocks)
    search = inradius_search(found, found.new_points(found.support(_START)[1]))
    return _epsilon(search, rank, EpsilonSearch.QHULL)
