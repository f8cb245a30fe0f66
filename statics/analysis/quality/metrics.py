"""Quality of one grasp: Ferrari-Canny epsilon (L1, Linf), wrench-space volume,
singular values and isotropy of the grasp map, and the task-wrench scale.

Wrench coordinates are made commensurate with a characteristic length L [m]:
``w_L = [f; tau / L]`` (all in N). By default L is the largest distance from
the object origin to a contact; every result says which L it used. Scaling
the grasp (contact points and torsional coefficients gamma [m]) by s, with
the default L, leaves epsilon and the volume unchanged. The epsilons of the
scaled wrench sets are defined and computed in :mod:`statics.analysis.quality.epsilon`.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from scipy.spatial import QhullError

from statics.analysis.quality.epsilon import l1_epsilons, linf_epsilon
from statics.analysis.quality.results import (
    Quality,
    QualityMetric,
    QualityStatus,
    TaskStatus,
    TaskWrenchScale,
    WrenchNorm,
)
from statics.analysis.quality.search import EPSILON_TOLERANCE, GrowingHull, qhull_message
from statics.exceptions import InvalidValueError
from statics.model.cones import DEFAULT_EDGES, ConeApproximation
from statics.model.grasp import Grasp
from statics.solvers import highs_lp, numerical_rank
from statics.validation import as_array, as_real, freeze


def _check_grasp(grasp: object) -> Grasp:
    if not isinstance(grasp, Grasp):
        raise InvalidValueError("grasp", grasp, "a statics.Grasp")
    return grasp


#: Contacts within this distance [m] of the object's origin are at the origin (a
#: nanometre: far below any contact offset, far above the round-off of poses).
AT_ORIGIN = 1e-9


def default_lengths(points: np.ndarray) -> np.ndarray:
    """The default characteristic length of grasps with contacts at ``points`` (..., k, 3)
    [m]: the largest contact distance from the origin, 1 m where that is at most
    :data:`AT_ORIGIN` (a rigid attachment at the object's frame, whose offset is
    round-off: dividing torques by it would make the problems singular; the length only
    scales them, the answers do not depend on it) (...,)."""
    length = np.linalg.norm(points, axis=-1).max(axis=-1)
    return np.where(length > AT_ORIGIN, length, 1.0)


def check_length(length: float) -> float:
    """A characteristic length given by a user, as a float.

    Raises:
        InvalidValueError: not a finite real number > 0 [m].
    """
    value = as_real("length", length, "a finite characteristic length > 0 [m]")
    if value <= 0.0:
        raise InvalidValueError("length", length, "a finite characteristic length > 0 [m]")
    return value


def characteristic_length(grasp: Grasp, length: float | None = None) -> float:
    """The torque scale L [m]: ``length`` if given (> 0), else the largest distance
    from the object origin to a contact (1 m if every contact is at the origin)."""
    grasp = _check_grasp(grasp)
    if length is not None:
        return check_length(length)
    return float(default_lengths(np.array([c.oMc.translation for c in grasp.contacts])))


def scale_torques(wrenches: np.ndarray, length: float | np.ndarray) -> np.ndarray:
    """``[f; tau / L]`` for wrenches (..., 6, g); ``length`` scalar or (...,)."""
    scale = np.ones((*np.shape(length), 6, 1))
    scale[..., 3:, :] = 1.0 / np.asarray(length)[..., None, None]
    return wrenches * scale


def _volume_l1(W: np.ndarray) -> tuple[float, QualityStatus, int, int, str]:
    """Volume of ``conv(columns of W)``: value, status, rank, facets, message."""
    rank = numerical_rank(W)
    if rank < 6:
        return 0.0, QualityStatus.RANK_DEFICIENT, rank, 0, ""
    if numerical_rank(W - W[:, :1]) < 6:  # flat: on a hyperplane that misses the origin
        return 0.0, QualityStatus.OK, rank, 0, ""
    try:
        hull = GrowingHull(W.T).hull
    except QhullError as error:
        return 0.0, QualityStatus.QHULL_ERROR, rank, 0, qhull_message(error)
    return float(hull.volume), QualityStatus.OK, rank, len(hull.equations), ""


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
    """Ferrari-Canny epsilon [N] (:mod:`statics.analysis.quality.epsilon`), torques
    divided by L [m].

    Returns a :class:`Quality`; not-force-closure and degenerate grasps give
    0.0 with a status saying why, never an exception from qhull.
    """
    grasp = _check_grasp(grasp)
    norm = WrenchNorm.parse(norm)
    approximation = ConeApproximation.parse(approximation)
    L = characteristic_length(grasp, length)
    W = scale_torques(grasp.primitive_wrenches(edges, approximation), L)
    if norm is WrenchNorm.L1:
        result = next(l1_epsilons(W[None], iterations=0))
    else:
        result = linf_epsilon(_contact_blocks(grasp, W, edges, approximation))
    return Quality(
        result.value,
        result.status,
        QualityMetric.EPSILON,
        norm,
        L,
        edges,
        approximation,
        result.rank,
        result.facets,
        result.message,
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
    W = scale_torques(grasp.primitive_wrenches(edges, approximation), L)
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


def singular_values(G: np.ndarray) -> np.ndarray:
    """The 6 singular values (..., 6) of G (..., 6, m), descending, zero-padded when m < 6."""
    s = np.linalg.svd(G, compute_uv=False)
    return np.concatenate([s, np.zeros((*s.shape[:-1], 6 - s.shape[-1]))], axis=-1)


def sigma_min(grasp: Grasp, length: float | None = None) -> float:
    """Smallest singular value of ``G_L = [G_f; G_tau / L]`` (0 if rank < 6).

    ``length=1.0`` gives the raw SI grasp map; None the characteristic length.
    """
    L = characteristic_length(grasp, length)
    return float(singular_values(scale_torques(grasp.grasp_map(), L))[-1])


def isotropy(grasp: Grasp, length: float | None = None) -> float:
    """Isotropy index ``sigma_min / sigma_max`` of ``G_L`` in [0, 1] (1: isotropic)."""
    L = characteristic_length(grasp, length)
    s = singular_values(scale_torques(grasp.grasp_map(), L))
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
    freeze(scales, forces, bound)
    return TaskWrenchScale(
        float(scales[worst]), scales, worst, forces, status, bound, edges, approximation
    )
