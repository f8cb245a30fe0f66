"""The result types of grasp quality: statuses, :class:`Quality` of one grasp, the
epsilon of one wrench set (:class:`Epsilon`), :class:`TaskWrenchScale` and
:class:`BatchQuality` of many grasps."""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from statics.choices import Choice
from statics.model.cones import ConeApproximation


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
        facets: facets of the last hull built (for epsilon: the search's hull of the
            points found, :mod:`statics.analysis.quality.search`).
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
    """Outcome of :func:`~statics.analysis.quality.metrics.task_wrench_scale`."""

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
    """Quality of N grasps (:func:`~statics.analysis.quality.batch.evaluate_grasps`); arrays
    are (N,) and read-only.

    Attributes:
        force_closure: whether each grasp is in force closure: epsilon L1 > 0, which
            is equivalent (the verdicts of :func:`statics.analysis.closure.force_closure`).
        epsilon: Ferrari-Canny L1 epsilon [N] with torques divided by ``length``.
        epsilon_status: the status of each epsilon.
        sigma_min, isotropy: :func:`~statics.analysis.quality.metrics.sigma_min` and
            :func:`~statics.analysis.quality.metrics.isotropy` with the same length.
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


class EpsilonSearch(enum.Enum):
    """Which search settled an epsilon (:class:`Epsilon`)."""

    NONE = "no search: settled by the rank, flatness or a separating direction"
    QHULL = "the expanding-polytope search on qhull's hulls"
    COMPILED = "the compiled expanding-polytope search (numba)"


@dataclass(frozen=True)
class Epsilon:
    """The Ferrari-Canny epsilon of one wrench set (torques scaled) and how it was found.

    Attributes:
        value: epsilon [N]; 0.0 unless ``OK``.
        status: ``OK``, or why the value is 0.0.
        rank: rank of the wrenches (< 6 means RANK_DEFICIENT).
        facets: facets of the last hull built (0 when no search ran).
        message: qhull's message when it failed, else "".
        search: which search answered (the compiled one falls back to qhull's hulls
            where its own hull is doubtful).
    """

    value: float
    status: QualityStatus
    rank: int
    facets: int
    message: str
    search: EpsilonSearch
