"""``python -m benchmarks``: see :mod:`benchmarks.run`.

Every timing is on one core: the BLAS and OpenMP thread pools are limited to one
thread before numpy loads (so no library spins a second core behind a "serial"
number; the Dask workers of the cluster benchmark run one thread each).
"""

import os
import sys

for variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(variable, "1")

from benchmarks.run import main  # noqa: E402  (after the thread limits)

sys.exit(main())
