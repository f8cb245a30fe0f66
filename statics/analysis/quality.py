"""Grasp quality: Ferrari-Canny epsilon, singular values of G, wrench-space volume,
task-wrench scale, and batch evaluation of many grasps.

Wrench coordinates are made commensurate with a characteristic length L [m]:
``w_L = [f; tau / L]`` (all in N). By default L is the largest distance from
the object origin to a contact; every result says which L it used. Scaling
the grasp (contact points and torsional coefficients gamma [m]) by s, with
the default L, leaves epsilon and the volume unchanged.

Ferrari-Canny epsilon [N per N of normal force] is the radius of the largest
ball centred at the origin inside a wrench set built from the primitive
wrenches ``w_ij`` (contact i, cone edge j, each with unit normal force):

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

Both are computed by the expanding polytope algorithm (EPA, as in GJK
penetration depth) on the support function
``h(u) = sum_i max(0, max_j u . w_ij)`` (O(k g) per direction; L1 is the case
of one summand, the union, without the origin), never enumerating the
``g^k`` sums of Linf: keep a set S of vertices of P, take the EPA_BATCH
facets of conv(S) closest to the origin, add the support points of P along
their normals, and stop when the closest facet is a supporting hyperplane of P.
Every facet of conv(S) bounds epsilon: the smallest offset from below (conv(S)
is inside P), ``min_f h(u_f)`` over the unit facet normals from above; the
search stops when the two meet (within 1e-12), which makes the offset exactly
epsilon, or as soon as the upper bound is <= EPSILON_TOLERANCE, which proves
the origin is not strictly inside P. Every step adds a vertex of P, so it ends
after at most vert(P) steps, and vert(P) is polynomial in k: O(m^5) in 6-D for
m pairwise non-parallel edge directions of the summands, m <= k (n + 1) for
n-edge cones (Gritzmann and Sturmfels, 1993), where the explicit sum has
``g^k`` points. S starts as the support points along the 7 vertex directions
of a regular simplex (completed, where they span less than R^6, by support
points along the normals of their affine hull). The vertices are known by their
generator indices (one per summand), and each step adds the new ones to qhull's
hull of S instead of rebuilding it. L1 of 4 soft fingers with 8 edges (64
wrenches) in force closure: a first hull of 7 points, about 5 additions, S ends
near 19 points and 330 facets, where the hull of all 64 has about 4,300 facets
and takes 4-5x as long. (From the 12 support points along ``+-e_i`` S ends
near 22 points and 480 facets, and the search takes 1.2x as long.) Linf of the
same grasps: S of 30-60 points, about 12 additions, 20-40 ms, where hulls of
the explicit sum take 40 s.

:func:`evaluate_grasps` first settles, for SEARCH_BLOCK grasps at a time, what
needs no hull: the ranks (SVD); a proof that the origin is not strictly inside
``conv(W)``, from SEPARATION_ITERATIONS Frank-Wolfe steps toward the point x of
``conv(W)`` closest to the origin (a direction ``u = -x / |x|`` with
``h(u) <= EPSILON_TOLERANCE``), which settles 85-90 % of the benchmark's grasps
that are not in force closure; and the simplex support points, whose span also
rules out a flat set. The search then runs on the others only. On the
benchmark's grasps (about half in force closure) that is about 0.8 ms per grasp
on a 2-core machine, 1.4-1.5x the throughput of searching every grasp from
``+-e_i``, and qhull's hulls and additions take 70-85 % of it: qhull's per-call
overhead dominates hulls this small. So where numba imports (:func:`search_is_compiled`,
the ``fast`` extra) the L1 search runs compiled instead,
:mod:`statics.analysis.compiled_epa`: the same search, on a hull of S kept by
beneath-beyond insertion, for all of a block's searched grasps in one call, about
0.3 ms per grasp in all (about 3x). A grasp on which the compiled hull is doubtful
(its status FAILED: a facet degenerate or beyond tolerance, new facets that do not
close the surface, a start thinner than HULL_TOLERANCE) is searched on qhull's hulls,
so both give the same statuses and epsilons (within 1e-15 relative on the benchmark's
grasps).
"""

from __future__ import annotations

import enum
import functools
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from types import ModuleType
from typing import Protocol

import numpy as np
import numpy.typing as npt
from scipy.spatial import ConvexHull, QhullError

from statics.choices import Choice
from statics.exceptions import (
    InvalidValueError,
    MissingDependencyError,
    ResourceLimitError,
    ShapeError,
)
from statics.limits import MAX_BATCH_BYTES, MAX_CONTACTS, batch_bytes
from statics.model.cones import DEFAULT_EDGES, ConeApproximation, polyhedral_cone
from statics.model.contacts import ContactModel, tangent_frames
from statics.model.grasp import Grasp
from statics.model.spatial import wrench_adjoints
from statics.solvers import RANK_TOLERANCE, highs_lp, numerical_rank, rank_from_singular_values
from statics.validation import as_array, as_int, as_real


@functools.cache
def _compiled_epa() -> ModuleType | None:
    """:mod:`statics.analysis.compiled_epa`, imported on the first search (numba takes
    0.3 s and 150 MB to import); None where numba (the `fast` extra) does not import."""
    try:
        from statics.analysis import compiled_epa
    except ImportError:
        return None
    return compiled_epa


def search_is_compiled() -> bool:
    """Whether the L1 search (ferrari_canny, evaluate_grasps) runs compiled: numba imports."""
    return _compiled_epa() is not None


#: Epsilons at or below this [N] count as zero: the origin is not strictly inside.
EPSILON_TOLERANCE = 1e-10
#: Largest distance [N] a point may lie outside a facet of an accepted hull.
HULL_TOLERANCE = 1e-9
#: evaluate_grasps builds grasp maps, primitive wrenches and singular values in chunks of this size.
BATCH_CHUNK = 10_000
#: Support points are added along the normals of this many closest facets per step.
EPA_BATCH = 4
#: Frank-Wolfe steps of evaluate_grasps' search for a direction that proves no force closure.
SEPARATION_ITERATIONS = 100
#: evaluate_grasps settles ranks, separations and search starts of this many grasps at a time.
SEARCH_BLOCK = 256


class WrenchNorm(Choice):
    """How contact forces are bounded in the Ferrari-Canny wrench set."""

    L1 = "L1"  # normal forces sum to at most 1 N
    LINF = "Linf"  # at most 1 N of normal force at every contact


class QualityMetric(enum.Enum):
    """Which number a :class:`Quality` holds."""

    EPSILON = "epsilon"  # radius of the largest origin-centred ball [N]
    VOLUME = "volume"  # volume of the wrench set [N^6]


class QualityStatus(enum.Enum):
    """Why a quality value is what it is; every status but OK comes with value 0.0."""

    OK = "ok"
    RANK_DEFICIENT = "the primitive wrenches span fewer than 6 dimensions"
    ORIGIN_NOT_INTERIOR = "the origin is not strictly inside the wrench set (or the set is flat)"
    QHULL_ERROR = "qhull failed on the wrench set"


@dataclass(frozen=True)
class Quality:
    """A grasp-quality value and how it was obtained.

    Attributes:
        value: epsilon [N] or volume [N^6] of the scaled wrench set; 0.0 unless ``OK``.
        status: ``OK``, or why the value is 0.0.
        metric: epsilon or volume.
        norm: L1 (union of the contacts' wrenches) or Linf (their Minkowski sum).
        length: characteristic length L [m]: torques were divided by it.
        edges, approximation: the polyhedral cones used.
        rank: rank of the primitive wrenches W (6 x g): < 6 means RANK_DEFICIENT.
        facets: facets of the last hull built (Linf: of conv(S), see the module docstring).
        message: qhull's message when it failed, else "".
    """

    value: float
    status: QualityStatus
    metric: QualityMetric
    norm: WrenchNorm
    length: float
    edges: int
    approximation: ConeApproximation
    rank: int
    facets: int = 0
    message: str = ""


class TaskStatus(enum.Enum):
    """Outcome of :func:`task_wrench_scale`."""

    RESISTED = "every wrench is resisted up to a positive scale"
    NOT_RESISTED = "a wrench cannot be resisted at any positive scale"


@dataclass(frozen=True, eq=False)
class TaskWrenchScale:
    """Largest scales of task wrenches a grasp resists with bounded normal forces.

    Attributes:
        scale: ``min(scales)``: every ``s w_j`` with ``0 <= s <= scale`` is resisted.
        scales: for each wrench ``w_j``, the largest s such that ``G f = -s w_j`` has
            a solution in the polyhedral cones with normal forces ``<= f_max`` (n,).
        worst: index of the wrench that sets ``scale``.
        forces: the contact forces ``f`` (n, m) resisting ``scales[j] * w_j``.
        status: whether ``scale > 0``.
        f_max: the normal-force bound of each contact [N] (k,).
        edges, approximation: the polyhedral cones used.
    """

    scale: float
    scales: np.ndarray
    worst: int
    forces: np.ndarray
    status: TaskStatus
    f_max: np.ndarray
    edges: int
    approximation: ConeApproximation


@dataclass(frozen=True, eq=False)
class BatchQuality:
    """Quality of N grasps (:func:`evaluate_grasps`); arrays are (N,).

    Attributes:
        force_closure: whether each grasp is in force closure: epsilon L1 > 0, which
            is equivalent (the verdicts of :func:`statics.analysis.closure.force_closure`).
        epsilon: Ferrari-Canny L1 epsilon [N] with torques divided by ``length``.
        epsilon_status: the status of each epsilon.
        sigma_min, isotropy: :func:`sigma_min` and :func:`isotropy` with the same length.
        length: characteristic length of each grasp [m].
        edges, approximation: the polyhedral cones used (inner).
    """

    force_closure: np.ndarray
    epsilon: np.ndarray
    epsilon_status: tuple[QualityStatus, ...]
    sigma_min: np.ndarray
    isotropy: np.ndarray
    length: np.ndarray
    edges: int
    approximation: ConeApproximation


def _check_grasp(grasp: object) -> Grasp:
    if not isinstance(grasp, Grasp):
        raise InvalidValueError("grasp", grasp, "a statics.Grasp")
    return grasp


def _lengths(points: np.ndarray) -> np.ndarray:
    """Largest contact distance from the origin over the contacts (..., k, 3); 1 m where 0."""
    length = np.linalg.norm(points, axis=-1).max(axis=-1)
    return np.where(length > 0.0, length, 1.0)


def _user_length(length: float) -> float:
    value = as_real("length", length, "a finite characteristic length > 0 [m]")
    if value <= 0.0:
        raise InvalidValueError("length", length, "a finite characteristic length > 0 [m]")
    return value


def characteristic_length(grasp: Grasp, length: float | None = None) -> float:
    """The torque scale L [m]: ``length`` if given (> 0), else the largest distance
    from the object origin to a contact (1 m if every contact is at the origin)."""
    grasp = _check_grasp(grasp)
    if length is not None:
        return _user_length(length)
    return float(_lengths(np.array([c.oMc.translation for c in grasp.contacts])))


def _scale_torques(wrenches: np.ndarray, length: float | np.ndarray) -> np.ndarray:
    """``[f; tau / L]`` for wrenches (..., 6, g); ``length`` scalar or (...,)."""
    scale = np.ones((*np.shape(length), 6, 1))
    scale[..., 3:, :] = 1.0 / np.asarray(length)[..., None, None]
    return wrenches * scale


class _GrowingHull:
    """qhull hull of a growing point set (n, 6): without pre-merging ('Q0', 2-4x faster)
    and incremental (new points are added to the hull, not rebuilt from scratch) while
    every point stays inside every facet (within HULL_TOLERANCE); otherwise, from then
    on, rebuilt with qhull's default merging.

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
        """Facet hyperplanes (f, 7): ``[u, -offset]`` with unit outward normals u."""
        return self.hull.equations

    def add(self, points: np.ndarray) -> None:
        """Add points (q, 6) to the set."""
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


def _first_line(error: QhullError) -> str:
    return str(error).strip().splitlines()[0]


def _epsilon_l1(W: np.ndarray) -> tuple[float, QualityStatus, int, int, str]:
    """Epsilon of ``conv(columns of W)`` (6 x g, torques scaled): value, status, rank,
    facets, message. The expanding-polytope search with one summand: exact, and
    several times faster than the full hull, since it builds the hull of the points
    near the origin's closest facets only."""
    return next(_epsilon_l1_batch(W[None], 0))


def _volume_l1(W: np.ndarray) -> tuple[float, QualityStatus, int, int, str]:
    """Volume of ``conv(columns of W)``: value, status, rank, facets, message."""
    rank = numerical_rank(W)
    if rank < 6:
        return 0.0, QualityStatus.RANK_DEFICIENT, rank, 0, ""
    if numerical_rank(W - W[:, :1]) < 6:  # flat: on a hyperplane that misses the origin
        return 0.0, QualityStatus.OK, rank, 0, ""
    try:
        hull = _GrowingHull(W.T).hull
    except QhullError as error:
        return 0.0, QualityStatus.QHULL_ERROR, rank, 0, _first_line(error)
    return float(hull.volume), QualityStatus.OK, rank, len(hull.equations), ""


def _support(blocks: np.ndarray, directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Support function ``h(u)`` (q,) of the Minkowski sum of the contacts' generators
    ``blocks`` (k, g, 6) along ``directions`` (q, 6), and the generator each summand
    contributes to the support point (q, k)."""
    values = directions @ blocks.transpose(0, 2, 1)  # (k, q, g)
    best = values.argmax(axis=2)
    k, q = best.shape
    heights = values[np.arange(k)[:, None], np.arange(q), best].sum(axis=0)
    return heights, best.T


class _Vertices(Protocol):
    """The vertices of a wrench set P found so far, each known by its generator indices,
    so that a vertex found again is recognised without comparing coordinates."""

    def support(self, directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``h(u)`` (q,) along ``directions`` (q, 6), and the indices of the support points."""
        ...

    def new_points(self, best: np.ndarray) -> np.ndarray:
        """The points (p, 6) of the indices ``best`` not found before; now they are."""
        ...


class _SupportSet:
    """Vertices of the Minkowski sum of ``conv(blocks[i])`` (k, g, 6): one generator index
    per summand (rows of k indices)."""

    def __init__(self, blocks: np.ndarray) -> None:
        self.blocks = blocks
        self.keys: set[tuple[int, ...]] = set()

    def support(self, directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return _support(self.blocks, directions)

    def new_points(self, best: np.ndarray) -> np.ndarray:
        fresh = []
        for row in best.tolist():
            key = tuple(row)
            if key not in self.keys:
                self.keys.add(key)
                fresh.append(row)
        rows = np.array(fresh, dtype=int).reshape(-1, self.blocks.shape[0])
        return self.blocks[np.arange(self.blocks.shape[0]), rows].sum(axis=1)


class _PointSet:
    """Vertices of ``conv(points)`` (g, 6), the L1 wrench set: one point index each."""

    def __init__(self, points: np.ndarray) -> None:
        self.points = points
        self.found = np.zeros(len(points), dtype=bool)

    def support(self, directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        values = directions @ self.points.T
        best = values.argmax(axis=1)
        return values[np.arange(len(best)), best], best

    def new_points(self, best: np.ndarray) -> np.ndarray:
        fresh = np.zeros(len(self.points), dtype=bool)
        fresh[best] = True
        fresh &= ~self.found
        self.found |= fresh
        return self.points[fresh]


def _spanning(found: _Vertices, S: np.ndarray) -> np.ndarray:
    """Vertices S of a 6-D set P completed to an affine hull R^6 by the support points
    along the normals of their affine hull, which adds a dimension each round."""
    for _ in range(6):
        _, s, Vt = np.linalg.svd(S - S[0])
        dim = rank_from_singular_values(s)
        if dim == 6:
            break
        normals = np.vstack([Vt[dim:], -Vt[dim:]])
        S = np.vstack([S, found.new_points(found.support(normals)[1])])
    return S


def _started(points: np.ndarray, start: np.ndarray, spans: bool) -> tuple[_PointSet, np.ndarray]:
    """The point set ``points`` (g, 6) with the support points ``start`` found, and the
    search's first vertices: those, completed by :func:`_spanning` unless they ``spans``
    R^6 already."""
    found = _PointSet(points)
    S = found.new_points(start)
    return found, S if spans else _spanning(found, S)


def _expand(
    found: _Vertices, S: np.ndarray, rank: int
) -> tuple[float, QualityStatus, int, int, str]:
    """Epsilon of the 6-D set P by EPA from its vertices S (affine hull R^6): value,
    status, rank, facets, message.

    The facets of conv(S), which is inside P, bound epsilon: ``lower``, the smallest
    facet offset, from below; ``upper = min_f h(u_f)`` over the unit facet normals
    from above. The search stops when they meet (within 1e-12), or when
    ``upper <= EPSILON_TOLERANCE`` (no force closure: the exact negative value is
    not needed).
    """
    tolerance = 1e-12 * max(1.0, np.abs(S).max())
    try:
        hull = _GrowingHull(S)
        while True:
            normals, offsets = hull.equations[:, :-1], -hull.equations[:, -1]
            heights, best = found.support(normals)
            lower, upper = offsets.min(), heights.min()
            if upper <= EPSILON_TOLERANCE or upper - lower <= tolerance:
                break
            count = min(EPA_BATCH, len(offsets))
            closest = np.argpartition(offsets, count - 1)[:count]
            closest = closest[heights[closest] - offsets[closest] > tolerance]
            new = found.new_points(best[closest])
            if len(new) == 0:
                break
            hull.add(new)
    except QhullError as error:
        return 0.0, QualityStatus.QHULL_ERROR, rank, 0, _first_line(error)
    epsilon = float(min(lower, upper))
    if epsilon <= EPSILON_TOLERANCE:
        return 0.0, QualityStatus.ORIGIN_NOT_INTERIOR, rank, len(offsets), ""
    return epsilon, QualityStatus.OK, rank, len(offsets), ""


def _simplex_directions() -> np.ndarray:
    """The 7 unit vertex directions (7, 6) of a regular simplex centred at the origin
    (pairwise dot products -1/6), one of them along ``(1, ..., 1)``."""
    vertices = np.vstack([np.eye(6), np.full(6, (1.0 - np.sqrt(7.0)) / 6.0)])
    vertices -= vertices.mean(axis=0)
    return -vertices / np.linalg.norm(vertices, axis=1, keepdims=True)


#: The EPA starts from the support points along these directions (fewer hull facets
#: to grow than from the 12 coordinate directions +-e_i).
_START = _simplex_directions()


def _epsilon_linf(blocks: np.ndarray) -> tuple[float, QualityStatus, int, int, str]:
    """Epsilon of the Minkowski sum P of ``conv(blocks[i])`` (k, g, 6) by EPA, from the
    support points along ``_START``: value, status, rank, facets, message."""
    rank = numerical_rank(blocks.reshape(-1, 6))
    if rank < 6:
        return 0.0, QualityStatus.RANK_DEFICIENT, rank, 0, ""
    if numerical_rank((blocks - blocks[:, :1]).reshape(-1, 6)) < 6:  # P is flat
        return 0.0, QualityStatus.ORIGIN_NOT_INTERIOR, rank, 0, ""
    found = _SupportSet(blocks)
    S = _spanning(found, found.new_points(found.support(_START)[1]))
    return _expand(found, S, rank)


def _ranks(s: np.ndarray) -> np.ndarray:
    """:func:`rank_from_singular_values` of each row of ``s`` (n, r), descending."""
    return (s > RANK_TOLERANCE * s[:, :1]).sum(axis=1)


def _separated(points: np.ndarray, iterations: int) -> np.ndarray:
    """Which wrench sets ``conv(points[n])`` (m, g, 6) are proven not to hold the origin
    strictly inside (m,).

    Frank-Wolfe steps toward the point x of the set closest to the origin (Gilbert's
    algorithm): ``x <- x + t (w_j - x)``, ``j = argmin_j w_j . x``, t minimising |x|,
    run on the products ``w_j . x`` (updated through the Gram matrix ``w_i . w_j``).
    An iterate is a proof when ``u = -x / |x|`` separates:
    ``h(u) = -min_j w_j . x / |x| <= EPSILON_TOLERANCE``, checked again on the
    products of x itself (the updated ones carry round-off).
    """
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


def _epsilon_l1_batch(
    W: np.ndarray, iterations: int, compiled: bool | None = None
) -> Iterator[tuple[float, QualityStatus, int, int, str]]:
    """Epsilon of ``conv(columns of W[n])`` (n, 6, g, torques scaled) for n grasps,
    SEARCH_BLOCK grasps at a time: value, status, rank, facets, message each. The
    search runs compiled if ``compiled`` (which needs numba; None: where numba
    imports), else on qhull's hulls."""
    if compiled is None:
        compiled = search_is_compiled()
    for start in range(0, len(W), SEARCH_BLOCK):
        yield from _epsilon_l1_block(W[start : start + SEARCH_BLOCK], iterations, compiled)


def _compiled_search(
    points: np.ndarray, start: np.ndarray, spans: np.ndarray, grasps: np.ndarray
) -> dict[int, tuple[float, QualityStatus, int, int, str]]:
    """The compiled search (:mod:`statics.analysis.compiled_epa`) of the wrench sets
    ``points[i]`` (n, g, 6) of ``grasps`` (rank 6, not flat) from the support points
    ``start[i]`` (n, 7): at once where those span R^6 (``spans``), else one by one from
    them and :func:`_spanning`'s. Results by grasp, except where the search failed."""
    compiled_epa = _compiled_epa()
    if compiled_epa is None:
        raise MissingDependencyError("numba", "fast")
    status = {
        compiled_epa.OK: QualityStatus.OK,
        compiled_epa.NOT_INTERIOR: QualityStatus.ORIGIN_NOT_INTERIOR,
    }
    at_once = grasps[spans[grasps]]
    values, codes, facets = compiled_epa.search_many(
        np.ascontiguousarray(points[at_once]),
        start[at_once],
        EPA_BATCH,
        EPSILON_TOLERANCE,
        HULL_TOLERANCE,
    )
    outcomes = list(zip(at_once.tolist(), values.tolist(), codes.tolist(), facets.tolist()))
    for i in grasps[~spans[grasps]].tolist():
        found, _ = _started(points[i], start[i], False)
        value, code, count = compiled_epa.search(
            np.ascontiguousarray(points[i]),
            np.flatnonzero(found.found),
            EPA_BATCH,
            EPSILON_TOLERANCE,
            HULL_TOLERANCE,
        )
        outcomes.append((i, value, code, count))
    return {
        i: (value, status[code], 6, count, "")
        for i, value, code, count in outcomes
        if code != compiled_epa.FAILED
    }


def _epsilon_l1_block(
    W: np.ndarray, iterations: int, compiled: bool
) -> Iterator[tuple[float, QualityStatus, int, int, str]]:
    """:func:`_epsilon_l1_batch` of one block. For all its grasps at once: ranks,
    ``iterations`` steps of :func:`_separated`, the support points along ``_START``
    and whether they span R^6 (if they do, the set is not flat); then, for each grasp
    still undecided, the EPA of the module docstring: compiled, for all of them at
    once, if ``compiled``; on qhull's hulls where not, or where the compiled search
    failed.
    """
    n = len(W)
    rank = _ranks(np.linalg.svd(W, compute_uv=False))
    points = W.transpose(0, 2, 1)
    separated = np.zeros(n, dtype=bool)
    full = np.flatnonzero(rank == 6)
    separated[full] = _separated(points[full], iterations)
    undecided = np.flatnonzero((rank == 6) & ~separated)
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
            yield 0.0, QualityStatus.RANK_DEFICIENT, r, 0, ""
        elif separated[i] or flat[i]:
            yield 0.0, QualityStatus.ORIGIN_NOT_INTERIOR, r, 0, ""
        elif i in fast:
            yield fast[i]
        else:
            yield _expand(*_started(points[i], start[i], spans[i]), r)


def _contact_blocks(
    grasp: Grasp, W: np.ndarray, edges: int, approximation: ConeApproximation
) -> np.ndarray:
    """Each contact's columns of W and the origin as rows (k, g_max + 1, 6), short ones
    padded by repetition: the vertices of each contact's truncated cone."""
    sizes = [cone.span.shape[1] for cone in grasp.cones(edges, approximation)]
    starts = np.cumsum([0, *sizes[:-1]])
    columns = starts[:, None] + np.minimum(np.arange(max(sizes)), np.array(sizes)[:, None] - 1)
    blocks = W.T[columns]
    return np.concatenate([blocks, np.zeros((len(sizes), 1, 6))], axis=1)


def ferrari_canny(
    grasp: Grasp,
    norm: WrenchNorm | str = WrenchNorm.L1,
    edges: int = DEFAULT_EDGES,
    approximation: ConeApproximation | str = ConeApproximation.INNER,
    length: float | None = None,
) -> Quality:
    """Ferrari-Canny epsilon [N] (module docstring), torques divided by L [m].

    Returns a :class:`Quality`; not-force-closure and degenerate grasps give
    0.0 with a status saying why, never an exception from qhull.
    """
    grasp = _check_grasp(grasp)
    norm = WrenchNorm.parse(norm)
    approximation = ConeApproximation.parse(approximation)
    L = characteristic_length(grasp, length)
    W = _scale_torques(grasp.primitive_wrenches(edges, approximation), L)
    if norm is WrenchNorm.L1:
        result = _epsilon_l1(W)
    else:
        result = _epsilon_linf(_contact_blocks(grasp, W, edges, approximation))
    value, status, rank, facets, message = result
    return Quality(
        value, status, QualityMetric.EPSILON, norm, L, edges, approximation, rank, facets, message
    )


def wrench_space_volume(
    grasp: Grasp,
    edges: int = DEFAULT_EDGES,
    approximation: ConeApproximation | str = ConeApproximation.INNER,
    length: float | None = None,
) -> Quality:
    """Volume [N^6] of the L1 wrench set ``conv(union_i {w_ij})`` with torques divided by L.

    Defined for any grasp, in force closure or not: ``OK`` with 0.0 when the set is
    flat (on a hyperplane that misses the origin), ``RANK_DEFICIENT`` when rank W < 6.
    """
    grasp = _check_grasp(grasp)
    approximation = ConeApproximation.parse(approximation)
    L = characteristic_length(grasp, length)
    W = _scale_torques(grasp.primitive_wrenches(edges, approximation), L)
    value, status, rank, facets, message = _volume_l1(W)
    return Quality(
        value,
        status,
        QualityMetric.VOLUME,
        WrenchNorm.L1,
        L,
        edges,
        approximation,
        rank,
        facets,
        message,
    )


def _singular_values(G: np.ndarray) -> np.ndarray:
    """The 6 singular values (..., 6) of G (..., 6, m), descending, zero-padded when m < 6."""
    s = np.linalg.svd(G, compute_uv=False)
    return np.concatenate([s, np.zeros((*s.shape[:-1], 6 - s.shape[-1]))], axis=-1)


def sigma_min(grasp: Grasp, length: float | None = None) -> float:
    """Smallest singular value of ``G_L = [G_f; G_tau / L]`` (0 if rank < 6).

    ``length=1.0`` gives the raw SI grasp map; None the characteristic length.
    """
    L = characteristic_length(grasp, length)
    return float(_singular_values(_scale_torques(grasp.grasp_map(), L))[-1])


def isotropy(grasp: Grasp, length: float | None = None) -> float:
    """Isotropy index ``sigma_min / sigma_max`` of ``G_L`` in [0, 1] (1: isotropic)."""
    L = characteristic_length(grasp, length)
    s = _singular_values(_scale_torques(grasp.grasp_map(), L))
    return float(s[-1] / s[0])


def task_wrench_scale(
    grasp: Grasp,
    wrenches: npt.ArrayLike,
    f_max: float | npt.ArrayLike = 1.0,
    edges: int = DEFAULT_EDGES,
    approximation: ConeApproximation | str = ConeApproximation.INNER,
) -> TaskWrenchScale:
    """Largest scale s of each task wrench the grasp resists, and their minimum.

    For each object wrench ``w`` (6,) or row of ``wrenches`` (n, 6) [N, N m],
    object frame, a linear program (HiGHS):
    ``max s  s.t.  G F a = -s w,  a >= 0,  f_z,i = (F a)_z,i <= f_max_i``.

    Raises:
        InvalidValueError: a zero wrench, or ``f_max`` not > 0.
    """
    grasp = _check_grasp(grasp)
    approximation = ConeApproximation.parse(approximation)
    w = as_array("wrenches", np.atleast_2d(wrenches), (None, 6))
    if np.any(~w.any(axis=1)):
        raise InvalidValueError("wrenches", w, "non-zero wrenches (the scale of 0 is unbounded)")
    k = len(grasp)
    given = as_array("f_max", f_max, ()) if np.ndim(f_max) == 0 else as_array("f_max", f_max, (k,))
    bound = np.broadcast_to(given, (k,)).copy()
    if not np.all(np.isfinite(bound)) or np.any(bound <= 0.0):
        raise InvalidValueError("f_max", f_max, f"normal-force bounds > 0 [N], scalar or ({k},)")
    F = grasp.span_matrix(edges, approximation)
    W = grasp.grasp_map() @ F
    normal_rows = [s.start + c.model.normal_index for s, c in zip(grasp.slices, grasp.contacts)]
    g = F.shape[1]
    c = np.zeros(g + 1)
    c[-1] = -1.0
    A_ub = np.hstack([F[normal_rows], np.zeros((k, 1))])
    scales, forces = np.zeros(len(w)), np.zeros((len(w), grasp.dim))
    for j, wrench in enumerate(w):
        A_eq = np.hstack([W, wrench[:, None]])
        lp = highs_lp(c, A_ub=A_ub, b_ub=bound, A_eq=A_eq, b_eq=np.zeros(6), bounds=(0.0, None))
        x = lp.require("task-wrench scale")
        scales[j], forces[j] = x[-1], F @ x[:-1]
    worst = int(np.argmin(scales))
    status = TaskStatus.RESISTED if scales[worst] > EPSILON_TOLERANCE else TaskStatus.NOT_RESISTED
    for array in (scales, forces, bound):
        array.flags.writeable = False
    return TaskWrenchScale(
        float(scales[worst]), scales, worst, forces, status, bound, edges, approximation
    )


def batch_grasp_maps(
    points: npt.ArrayLike, normals: npt.ArrayLike, model: ContactModel | str = "soft"
) -> np.ndarray:
    """Grasp maps (N, 6, k d) of N grasps with contacts at ``points`` (N, k, 3) [m] and
    inward ``normals`` (N, k, 3), contact frames from :func:`statics.model.contacts.tangent_frames`:
    the same matrices as ``Grasp.from_points_normals(points[n], normals[n], model)``."""
    points = as_array("points", points, (None, None, 3))
    normals = as_array("normals", normals, points.shape)
    model = ContactModel.parse(model)
    n, k = points.shape[:2]
    R = tangent_frames(normals).reshape(-1, 3, 3)
    blocks = wrench_adjoints(R, points.reshape(-1, 3)) @ model.basis  # (N k, 6, d)
    return blocks.reshape(n, k, 6, model.dim).transpose(0, 2, 1, 3).reshape(n, 6, k * model.dim)


def _progress(done: int, total: int) -> None:
    """A one-line progress bar on stderr."""
    filled = 30 * done // total
    sys.stderr.write(f"\r[{'#' * filled}{'.' * (30 - filled)}] {done}/{total}")
    if done == total:
        sys.stderr.write("\n")
    sys.stderr.flush()


def check_batch_size(grasps: int, contacts: int, edges: int) -> None:
    """Refuse a batch whose arrays would exceed :data:`~statics.limits.MAX_BATCH_BYTES`.

    Raises:
        ResourceLimitError: too many contacts per grasp, or too many grasps for the memory.
    """
    if contacts > MAX_CONTACTS:
        raise ResourceLimitError("contacts per grasp", contacts, f"at most {MAX_CONTACTS}")
    need = batch_bytes(grasps, contacts, edges)
    if need > MAX_BATCH_BYTES:
        most = MAX_BATCH_BYTES // batch_bytes(1, contacts, edges)
        raise ResourceLimitError(
            "number of grasps",
            grasps,
            f"at most {most} grasps of {contacts} contacts with {edges} edges at once "
            f"(they would need {need / 2**30:.1f} GiB, the limit is "
            f"{MAX_BATCH_BYTES / 2**30:.0f} GiB); evaluate them in smaller batches",
        )


def evaluate_grasps(
    points: npt.ArrayLike,
    normals: npt.ArrayLike,
    mu: float = 0.5,
    model: ContactModel | str = "soft",
    gamma: float = 0.02,
    edges: int = DEFAULT_EDGES,
    length: float | None = None,
    progress: bool = False,
    chunk: int = BATCH_CHUNK,
) -> BatchQuality:
    """Force closure, epsilon L1, sigma_min and isotropy of N grasps at once.

    ``points`` (N, k, 3) [m] and inward ``normals`` (N, k, 3), one friction
    model for all contacts, inner cones with ``edges`` edges. Grasp maps,
    primitive wrenches and singular values are built in batch, ``chunk``
    grasps at a time (memory O(chunk), results equal for any chunk); ranks,
    proofs of no force closure and search starts for blocks of them (module
    docstring); the epsilon search (compiled where numba imports) runs on the grasps
    still undecided, and decides force closure too (epsilon L1 > 0).
    Equal to one-by-one :func:`force_closure` and :func:`ferrari_canny` on
    ``Grasp.from_points_normals(...)``.
    """
    points = as_array("points", points, (None, None, 3))
    normals = as_array("normals", normals, points.shape)
    model = ContactModel.parse(model)
    if isinstance(chunk, bool) or not isinstance(chunk, int | np.integer) or chunk < 1:
        raise InvalidValueError("chunk", chunk, "a whole number of grasps >= 1")
    cone = polyhedral_cone(model, mu, gamma, edges, ConeApproximation.INNER)
    n, k = points.shape[:2]
    if n == 0 or k == 0:
        raise ShapeError("points", points.shape, "(N, k, 3) with N >= 1 grasps of k >= 1 contacts")
    check_batch_size(min(n, chunk), k, int(edges))  # one chunk's intermediates at a time
    if not isinstance(progress, (bool, np.bool_)):
        raise InvalidValueError("progress", progress, "True or False")
    user_length = None if length is None else _user_length(length)
    lengths, epsilon, sigma, iso = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
    statuses: list[QualityStatus] = []
    for start in range(0, n, chunk):
        part = slice(start, min(start + chunk, n))
        lengths[part] = _lengths(points[part]) if user_length is None else user_length
        G = batch_grasp_maps(points[part], normals[part], model)
        W_L = np.einsum("nrkd,dg->nrkg", G.reshape(-1, 6, k, model.dim), cone.span)
        W_L = W_L.reshape(len(G), 6, -1)
        W_L[:, 3:] *= (1.0 / lengths[part])[:, None, None]  # _scale_torques, in place
        s = _singular_values(_scale_torques(G, lengths[part]))
        sigma[part], iso[part] = s[:, -1], s[:, -1] / s[:, 0]
        for i, (value, status, *_) in enumerate(
            _epsilon_l1_batch(W_L, SEPARATION_ITERATIONS), start
        ):
            epsilon[i] = value
            statuses.append(status)
            if progress and (i + 1 == n or (i + 1) % max(1, n // 100) == 0):
                _progress(i + 1, n)
    closure = np.array([status is QualityStatus.OK for status in statuses], dtype=bool)
    for array in (closure, epsilon, sigma, iso, lengths):
        array.flags.writeable = False
    return BatchQuality(
        closure,
        epsilon,
        tuple(statuses),
        sigma,
        iso,
        lengths,
        edges,
        ConeApproximation.INNER,
    )


def random_sphere_grasps(
    n: int, k: int, seed: int, radius: float = 0.05
) -> tuple[np.ndarray, np.ndarray]:
    """N seeded random grasps of k contacts on a sphere of ``radius`` [m], object frame
    at its centre: ``points`` (n, k, 3) [m] uniform on the sphere and inward ``normals``
    (n, k, 3), unnormalised, tilted from the radial line by about 20 degrees (rms)."""
    n, k = as_int("n", n, 1), as_int("k", k, 1, MAX_CONTACTS)
    seed = as_int("seed", seed, 0)
    radius = as_real("radius", radius, "a finite radius > 0 [m]")
    if radius <= 0.0:
        raise InvalidValueError("radius", radius, "a finite radius > 0 [m]")
    rng = np.random.default_rng(seed)
    points = rng.normal(size=(n, k, 3))
    points *= radius / np.linalg.norm(points, axis=2, keepdims=True)
    normals = -points / radius + 0.3 * rng.normal(size=(n, k, 3))
    return points, normals
