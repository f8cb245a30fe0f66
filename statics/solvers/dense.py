"""Dense linear solves by LAPACK's ``dgesv`` (LU with partial pivoting), called directly.

``numpy.linalg.solve`` makes the same LAPACK call, but its per-call work (type
resolution, error state, a copy into a stacked layout) costs more than the
solve itself for the small systems of the certificates (6 to 60 unknowns).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg.lapack


def solve(K: np.ndarray, rhs: np.ndarray) -> np.ndarray | None:
    """``K^-1 rhs`` for a square ``K`` (n, n) and ``rhs`` (n,) or (n, k); None when LAPACK
    finds ``K`` exactly singular (a zero pivot)."""
    _, _, x, info = scipy.linalg.lapack.dgesv(K, rhs)
    return x if info == 0 else None
