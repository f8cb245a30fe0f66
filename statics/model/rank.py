"""The numerical-rank rule, written once for every rank and null space of the library.

A singular value counts when it exceeds :data:`RANK_TOLERANCE` times a
scale: by default the largest singular value ``sigma_1``, so the rank is the
same in any unit (``rank(c A) = rank(A)`` for every ``c > 0``, even 1e-12).
A matrix of differences or residuals, whose own ``sigma_1`` is round-off,
passes the scale of the matrix it came from (``scale=``), so that round-off
has rank 0. A zero (or empty) matrix has rank 0.

Wrenches mix forces [N] and torques [N m]: their rank is taken after the
torques are divided by a characteristic length (see
:func:`statics.analysis.quality.characteristic_length`), which makes it the
same in any unit of length too.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg.lapack

#: Relative singular-value threshold for ranks and null spaces.
RANK_TOLERANCE = 1e-10


def rank_from_singular_values(s: np.ndarray, scale: float | None = None) -> int:
    """Number of singular values ``s`` (descending) above ``RANK_TOLERANCE * scale``.

    ``scale`` defaults to ``s[0]``; a zero scale gives rank 0.
    """
    if s.size == 0:
        return 0
    reference = float(s[0]) if scale is None else float(scale)
    if not reference > 0.0:
        return 0
    return int(np.sum(s > RANK_TOLERANCE * reference))


def numerical_rank(matrix: np.ndarray, scale: float | None = None) -> int:
    """Rank of ``matrix`` (2-D) by :func:`rank_from_singular_values`; 0 for an empty matrix.

    The singular values come from LAPACK's ``dgesdd`` called directly (numpy's ``svd``
    makes the same call with more work around it).

    Raises:
        numpy.linalg.LinAlgError: ``dgesdd`` fails (a matrix that is not finite), as
            numpy's ``svd`` does.
    """
    if matrix.size == 0:
        return 0
    _, s, _, info = scipy.linalg.lapack.dgesdd(matrix, compute_uv=0)
    if info != 0:
        raise np.linalg.LinAlgError(f"SVD did not converge (LAPACK dgesdd info = {info})")
    return rank_from_singular_values(s, scale)
