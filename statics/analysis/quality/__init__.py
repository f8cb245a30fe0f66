"""Grasp quality: Ferrari-Canny epsilon, singular values of G, wrench-space volume,
task-wrench scale, and batch evaluation of many grasps.

The modules, bottom to top:

- :mod:`~statics.analysis.quality.results`: the result types and statuses.
- :mod:`~statics.analysis.quality.search`: the expanding-polytope search for the
  inradius of a convex set in R^d about the origin, on any support-function oracle.
- :mod:`~statics.analysis.quality.compiled`: the same search for the L1 epsilon,
  compiled with numba (imported on the first search, where numba imports).
- :mod:`~statics.analysis.quality.epsilon`: the L1 and Linf epsilons of wrench sets.
- :mod:`~statics.analysis.quality.metrics`: the quality of one grasp.
- :mod:`~statics.analysis.quality.batch`: many grasps at once, in chunks, on Dask.
"""

from statics.analysis.quality.batch import (
    BATCH_CHUNK,
    batch_grasp_maps,
    check_batch_size,
    evaluate_grasps,
    evaluate_grasps_chunked,
    random_sphere_grasps,
)
from statics.analysis.quality.epsilon import (
    SEARCH_BLOCK,
    SEPARATION_ITERATIONS,
    l1_epsilons,
    linf_epsilon,
    search_is_compiled,
    separated,
)
from statics.analysis.quality.metrics import (
    characteristic_length,
    ferrari_canny,
    isotropy,
    sigma_min,
    task_wrench_scale,
    wrench_space_volume,
)
from statics.analysis.quality.results import (
    BatchQuality,
    Epsilon,
    EpsilonSearch,
    Quality,
    QualityMetric,
    QualityStatus,
    TaskStatus,
    TaskWrenchScale,
    WrenchNorm,
)
from statics.analysis.quality.search import (
    EPA_BATCH,
    EPSILON_TOLERANCE,
    HULL_TOLERANCE,
    MEET_TOLERANCE,
    InradiusSearch,
    MinkowskiSum,
    PointSet,
    SearchStatus,
    SupportOracle,
    complete_vertices,
    hull_search,
    inradius_search,
    simplex_directions,
)

__all__ = [
    "BATCH_CHUNK",
    "EPA_BATCH",
    "EPSILON_TOLERANCE",
    "HULL_TOLERANCE",
    "MEET_TOLERANCE",
    "SEARCH_BLOCK",
    "SEPARATION_ITERATIONS",
    "BatchQuality",
    "Epsilon",
    "EpsilonSearch",
    "InradiusSearch",
    "MinkowskiSum",
    "PointSet",
    "Quality",
    "QualityMetric",
    "QualityStatus",
    "SearchStatus",
    "SupportOracle",
    "TaskStatus",
    "TaskWrenchScale",
    "WrenchNorm",
    "batch_grasp_maps",
    "characteristic_length",
    "check_batch_size",
    "complete_vertices",
    "evaluate_grasps",
    "evaluate_grasps_chunked",
    "ferrari_canny",
    "hull_search",
    "inradius_search",
    "isotropy",
    "l1_epsilons",
    "linf_epsilon",
    "random_sphere_grasps",
    "search_is_compiled",
    "separated",
    "sigma_min",
    "simplex_directions",
    "task_wrench_scale",
    "wrench_space_volume",
]
