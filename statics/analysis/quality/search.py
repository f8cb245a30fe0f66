"""The inradius of a convex set about the origin, by the expanding-polytope search.

A compact convex set P in R^d (d >= 2) is known only through its support function
``h(u) = max_{x in P} u . x``, evaluated by an *oracle* (:class:`SupportOracle`) that
also returns the support points. The search finds

    ``r = min_{|u| = 1} h(u)``,

the signed distance from the origin to the boundary of P: the radius of the largest
ball centred at the origin inside P when the origin is strictly inside (r > 0), and
r <= 0 when it is not. The Ferrari-Canny epsilon of a grasp is r of its wrench set
(:mod:`statics.analysis.quality.epsilon`); the wrench capacity of an arm and hand is r
of the set of extra wrenches it resists, whose support function is one LP per
direction.

The expanding polytope algorithm (EPA, as in GJK's penetration depth): keep a set S
of points of P, starting from the given vertices (completed, where their affine hull
is smaller than R^d, by the support points along the normals of that hull), and
qhull's hull conv(S), which is inside P. Each facet f of conv(S), with unit outward
normal u_f and offset o_f (``u_f . x <= o_f`` on conv(S)), bounds r:

- from below, ``lower = min_f o_f``: when it is >= 0 the origin is inside conv(S), whose
  inradius it is, and ``h_S <= h`` gives ``lower <= r`` (while it is negative it bounds
  nothing, and the result says -inf);
- from above, ``upper = min h(u_f)`` over the facets asked so far: r is a minimum over
  all unit directions.

Each step asks the oracle along the normals of the ``batch`` facets closest to the
origin (the only ones that can hold the minimum offset up) and adds the support points
that lie beyond their facets; the search stops when the bounds meet (within
``tolerance * max(1, max |S|)``, :data:`MEET_TOLERANCE` by default), which makes lower
and upper both r to that tolerance, or as soon as ``upper <= interior_tolerance``, which
proves the origin is not strictly inside P (to that tolerance) without finding the
exact negative r. Every step adds a vertex of P, so on a polytope the search ends
after at most vert(P) steps, and it never needs the whole of P: for a Minkowski sum
of k polytopes vert(P) is polynomial in k (Gritzmann and Sturmfels, 1993), where the
explicit sum has exponentially many points.

The oracle protocol (:class:`SupportOracle`):

- ``support(directions)``: for unit ``directions`` (q, d), the heights ``h(u)`` (q,)
  and ``keys``, an array whose rows (first axis q) identify the support points (an
  index into a point list, a tuple of generator indices, an LP's basis...);
- ``new_points(keys)``: the points (p, d) of the rows of ``keys`` that it has not
  returned before (each point once: a point found again is not added to S twice);
  from then on they count as returned.

Exact heights make the bounds exact; an oracle that solves an LP per direction should
return heights at least as large as the true ones (an upper bound stays an upper
bound only then) and the support points themselves (points of P keep conv(S) inside
P). The start: the support points along :func:`simplex_directions`, the d + 1 vertex
directions of a regular simplex, give a first hull with few facets.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import numpy.typing as npt
from scipy.spatial import ConvexHull, QhullError

from statics.exceptions import ShapeError
from statics.solvers import rank_from_singular_values
from statics.validation import as_array, as_int, as_real, freeze

#: Inradii (epsilons) at or below this count as zero: the origin is not strictly inside.
EPSILON_TOLERANCE = 1e-10
#: Largest distance a point may lie outside a facet of an accepted hull, relative to
#: ``max(1, max |S|)``.
HULL_TOLERANCE = 1e-9
#: The bounds have met when they are within this of each other, relative to
#: ``max(1, max |S|)`` of the first vertices; a support point must lie this far beyond
#: a facet to be added.
MEET_TOLERANCE = 1e-12
#: Support points are added along the normals of this many closest facets per step.
EPA_BATCH = 4


class SupportOracle(Protocol):
    """A convex set P in R^d known by its support function and its support points,
    each support point known by a key, so that a point found again is recognised
    without comparing coordinates (module docstring)."""

    def support(self, directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``h(u)`` (q,) along the unit ``directions`` (q, d), and the keys of the
        support points (rows, first axis q)."""
        ...

    def new_points(self, keys: np.ndarray) -> np.ndarray:
        """The points (p, d) of the rows of ``keys`` not returned before; now they are."""
        ...


class PointSet:
    """The oracle of ``conv(points)`` (g, d): a support point is known by its index."""

    def __init__(self, points: np.ndarray) -> None:
        self.points = points
        #: Which points have been returned by :meth:`new_points` (g,).
        self.found = np.zeros(len(points), dtype=bool)

    def support(self, directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``h(u) = max_j u . points[j]`` (q,) and the maximising indices (q,)."""
        values = directions @ self.points.T
        best = values.argmax(axis=1)
        return values[np.arange(len(best)), best], best

    def new_points(self, keys: np.ndarray) -> np.ndarray:
        """The points of the indices ``keys`` (q,) not returned before."""
        fresh = np.zeros(len(self.points), dtype=bool)
        fresh[keys] = True
        fresh &= ~self.found
        self.found |= fresh
        return self.points[fresh]


class MinkowskiSum:
    """The oracle of the Minkowski sum ``sum_i conv(blocks[i])`` of k polytopes given by
    their generators ``blocks`` (k, g, d) (pad a shorter one by repeating a generator):
    a support point is known by the k generators it sums (rows of k indices)."""

    def __init__(self, blocks: np.ndarray) -> None:
        self.blocks = blocks
        self.keys: set[tuple[int, ...]] = set()

    def support(self, directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``h(u) = sum_i max_j u . blocks[i, j]`` (q,) and the maximising generators (q, k)."""
        values = directions @ self.blocks.transpose(0, 2, 1)  # (k, q, g)
        best = values.argmax(axis=2)
        k, q = best.shape
        heights = values[np.arange(k)[:, None], np.arange(q), best].sum(axis=0)
        return heights, best.T

    def new_points(self, keys: np.ndarray) -> np.ndarray:
        """The sums of the generator rows ``keys`` (q, k) not returned before."""
        fresh = []
        for row in keys.tolist():
            key = tuple(row)
            if key not in self.keys:
                self.keys.add(key)
                fresh.append(row)
        k = self.blocks.shape[0]
        rows = np.array(fresh, dtype=int).reshape(-1, k)
        return self.blocks[np.arange(k), rows].sum(axis=1)


class GrowingHull:
    """qhull's hull of a growing point set (n, d): without pre-merging ('Q0', faster)
    and incremental (new points are added to the hull, not rebuilt from scratch) while
    every point stays inside every facet (within HULL_TOLERANCE); otherwise, from then
    on, rebuilt with qhull's default merging (``incremental`` becomes False).

    Joggling ('QJ') is not used: on soft-finger wrench sets qhull escalates the joggle
    and the epsilon was seen off by up to 0.18.

    Raises:
        QhullError: qhull's default options failed too.
    """

    def __init__(self, points: np.ndarray) -> None:
        self.points = points
        self.incremental = True
        try:
            self.hull = ConvexHull(points, qhull_options="Q0", incremental=True)
        except QhullError:  # precision trouble without merging: let qhull merge
            self.incremental = False
            self.hull = ConvexHull(points)
            return
        if not self._tight():
            self._merge()

    @property
    def equations(self) -> np.ndarray:
        """Facet hyperplanes (f, d + 1): ``[u, -offset]`` with unit outward normals u."""
        return self.hull.equations

    def add(self, points: np.ndarray) -> None:
        """Add points (q, d) to the set."""
        self.points = np.vstack([self.points, points])
        if not self.incremental:
            self.hull = ConvexHull(self.points)
            return
        try:
            self.hull.add_points(points)
        except QhullError:
            self._merge()
            return
        if not self._tight():
            self._merge()

    def _tight(self) -> bool:
        outside = self.points @ self.equations[:, :-1].T + self.equations[:, -1]
        return bool(outside.max() <= HULL_TOLERANCE * max(1.0, np.abs(self.points).max()))

    def _merge(self) -> None:
        self.hull.close()
        self.incremental = False
        self.hull = ConvexHull(self.points)


def qhull_message(error: QhullError) -> str:
    """The first line of qhull's message (the rest is its option dump)."""
    return str(error).strip().splitlines()[0]


def simplex_directions(d: int) -> np.ndarray:
    """The d + 1 unit vertex directions (d + 1, d) of a regular simplex centred at the
    origin (pairwise dot products -1/d), one of them along ``(1, ..., 1)``."""
    d = as_int("d", d, 2)
    vertices = np.vstack([np.eye(d), np.full(d, (1.0 - np.sqrt(d + 1.0)) / d)])
    vertices -= vertices.mean(axis=0)
    return -vertices / np.linalg.norm(vertices, axis=1, keepdims=True)


def _affine_normals(S: np.ndarray) -> np.ndarray:
    """Orthonormal normals (d - dim, d) of the affine hull of the points S (m, d)."""
    _, s, Vt = np.linalg.svd(S - S[0])
    return Vt[rank_from_singular_values(s) :]


def complete_vertices(oracle: SupportOracle, vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Points ``vertices`` (m, d) of the oracle's set P completed to an affine hull R^d
    by the support points along the normals of their affine hull (each round adds a
    dimension, up to d rounds); the normals of the affine hull left, (d - dim, d),
    are empty unless P itself is flat (spans less than R^d).

    Returns:
        (S, normals): the points (m', d) and the normals left.
    """
    S, normals = vertices, _affine_normals(vertices)
    for _ in range(vertices.shape[1]):
        if len(normals) == 0:
            break
        new = oracle.new_points(oracle.support(np.vstack([normals, -normals]))[1])
        if len(new) == 0:  # no support point off the affine hull: P is flat
            break
        S = np.vstack([S, new])
        normals = _affine_normals(S)
    return S, normals


class SearchStatus(enum.Enum):
    """How :func:`inradius_search` ended."""

    CONVERGED = "the bounds met: lower and upper are the inradius"
    NOT_INTERIOR = "upper <= interior_tolerance, or met below 0: the origin is not strictly inside"
    STALLED = "no new support point beyond the closest facets: the bounds did not meet"
    FLAT = "the set spans less than R^d: it has no interior"
    QHULL_ERROR = "qhull failed on the points found"


@dataclass(frozen=True, eq=False)
class InradiusSearch:
    """The bounds of :func:`inradius_search` on ``r = min_{|u| = 1} h(u)``.

    Attributes:
        lower: ``lower <= r``: the smallest facet offset of the hull of the points found
            when the origin is inside it, else -inf.
        upper: ``r <= upper = h(weakest)``, the smallest support height along the facet
            normals asked (FLAT: along the normals of the set's affine hull); +inf if unknown.
        weakest: the unit direction (d,) along which the set reaches only ``upper``
            (read-only; NaN if unknown).
        status: how the search ended; ``CONVERGED``: ``upper - lower`` within the
            meeting tolerance (module docstring).
        facets: facets of the last hull.
        points: points of the set found (the hull's points).
        merged: the hull was rebuilt with qhull's merging (precision trouble without it).
        message: qhull's message when it failed, else "".
    """

    lower: float
    upper: float
    weakest: np.ndarray
    status: SearchStatus
    facets: int
    points: int
    merged: bool = False
    message: str = ""


def inradius_search(
    oracle: SupportOracle,
    vertices: npt.ArrayLike,
    *,
    batch: int = EPA_BATCH,
    interior_tolerance: float = EPSILON_TOLERANCE,
    tolerance: float = MEET_TOLERANCE,
) -> InradiusSearch:
    """Bounds on the inradius ``r = min_{|u| = 1} h(u)`` about the origin of the convex set
    P in R^d of ``oracle``, by the expanding-polytope search (module docstring).

    Args:
        oracle: the support function and support points of P (:class:`SupportOracle`).
        vertices: first points of P (m, d), m >= 1, d >= 2, typically
            ``oracle.new_points(oracle.support(simplex_directions(d))[1])``, so that the
            oracle does not return them again.
        batch: support points are added along the normals of this many closest facets
            per step.
        interior_tolerance: the search stops once ``upper`` is at or below this.
        tolerance: the bounds have met within this times ``max(1, max |S|)``; a support
            point must lie this far beyond a facet to be added (an oracle whose heights
            are a solver's, accurate to its tolerance, needs more than the default).

    Returns:
        An :class:`InradiusSearch`; a flat set or a qhull failure is a status, not an
        exception.

    Raises:
        ShapeError: ``vertices`` not (m, d) with m >= 1 and d >= 2.
    """
    S = as_array("vertices", vertices, (None, None))
    if S.shape[0] < 1 or S.shape[1] < 2:
        raise ShapeError("vertices", S.shape, "(m, d) points of the set, m >= 1, d >= 2")
    batch = as_int("batch", batch, 1)
    interior_tolerance = as_real("interior_tolerance", interior_tolerance)
    tolerance = as_real("tolerance", tolerance)
    S, normals = complete_vertices(oracle, S)
    if len(normals):
        return _flat(oracle, S, normals)
    try:
        hull = GrowingHull(S)
        return _expand(oracle, hull, batch, interior_tolerance, tolerance)
    except QhullError as error:
        weakest = np.full(S.shape[1], np.nan)
        freeze(weakest)
        message = qhull_message(error)
        return InradiusSearch(
            -np.inf, np.inf, weakest, SearchStatus.QHULL_ERROR, 0, len(S), message=message
        )


def _flat(oracle: SupportOracle, S: np.ndarray, normals: np.ndarray) -> InradiusSearch:
    """The FLAT answer: the smallest support height along the affine hull's normals +-n
    (``h(n) + h(-n)`` is the set's width along n, zero: so ``upper <= 0`` to round-off)."""
    directions = np.vstack([normals, -normals])
    heights, _ = oracle.support(directions)
    weakest = int(heights.argmin())
    direction = directions[weakest].copy()
    freeze(direction)
    return InradiusSearch(-np.inf, float(heights[weakest]), direction, SearchStatus.FLAT, 0, len(S))


def _expand(
    oracle: SupportOracle,
    hull: GrowingHull,
    batch: int,
    interior_tolerance: float,
    meet_tolerance: float,
) -> InradiusSearch:
    """The EPA steps from ``hull`` (affine hull R^d) until the bounds meet, ``upper <=
    interior_tolerance``, or no new support point is found.

    Raises:
        QhullError: qhull failed on the points found.
    """
    tolerance = meet_tolerance * max(1.0, np.abs(hull.points).max())
    upper, weakest = np.inf, np.full(hull.points.shape[1], np.nan)
    while True:
        normals, offsets = hull.equations[:, :-1], -hull.equations[:, -1]
        count = min(batch, len(offsets))
        closest = np.argpartition(offsets, count - 1)[:count]
        heights, keys = oracle.support(normals[closest])
        if heights.min() < upper:
            upper, weakest = float(heights.min()), normals[closest[heights.argmin()]]
        lower = float(offsets.min())
        met = upper - lower <= tolerance
        if upper <= interior_tolerance or met:
            break
        new = oracle.new_points(keys[heights - offsets[closest] > tolerance])
        if len(new) == 0:
            break
        hull.add(new)
    if upper <= interior_tolerance or (met and lower < 0.0):
        status = SearchStatus.NOT_INTERIOR  # met below zero: upper is within round-off of 0
    else:
        status = SearchStatus.CONVERGED if met else SearchStatus.STALLED
    direction = weakest.copy()
    freeze(direction)
    return InradiusSearch(
        lower if lower >= 0.0 else -np.inf,
        upper,
        direction,
        status,
        len(offsets),
        len(hull.points),
        merged=not hull.incremental,
    )


def hull_search(
    oracle: SupportOracle, vertices: npt.ArrayLike, *, tolerance: float = MEET_TOLERANCE
) -> np.ndarray:
    """The points of the oracle's polytope P whose hull is P itself: the expanding search
    of :func:`inradius_search` run until no facet of the hull has a support point beyond
    it (more than ``tolerance * max(1, max |S|)``), every facet then one of P's. Each step
    queries the normals of every facet (an oracle should answer a direction it was asked
    before without solving again) and adds at least one vertex of P, so that it ends
    after at most vert(P) steps.

    Returns:
        The points (n, d) found (P's vertices among them); fewer than d + 1 affinely
        independent ones when P is flat.

    Raises:
        ShapeError: ``vertices`` not (m, d) with m >= 1 and d >= 2.
        QhullError: qhull failed on the points found.
    """
    S = as_array("vertices", vertices, (None, None))
    if S.shape[0] < 1 or S.shape[1] < 2:
        raise ShapeError("vertices", S.shape, "(m, d) points of the set, m >= 1, d >= 2")
    S, normals = complete_vertices(oracle, S)
    if len(normals):
        return S
    hull = GrowingHull(S)
    bound = tolerance * max(1.0, np.abs(S).max())
    while True:
        equations = hull.equations
        heights, keys = oracle.support(equations[:, :-1])
        beyond = heights + equations[:, -1] > bound
        new = oracle.new_points(keys[beyond]) if beyond.any() else S[:0]
        if not len(new):
            return hull.points
        hull.add(new)
