"""The set-up of one QP (or LP), the data that every QP backend of the solver layer takes.

    min  x^T P x / 2 + c^T x   s.t.   A x = b,   G x <= h,   x_l <= x <= x_u.

:class:`QuadraticProgram` checks the shapes once; :class:`statics.solvers.PiqpProblem`
and :class:`statics.solvers.DaqpProblem` (or :func:`statics.solvers.qp_problem`,
which picks one) set it up in their solver, to be re-solved after ``update``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from statics.exceptions import InvalidValueError, ShapeError

#: Default absolute tolerance of the QP backends (PIQP's ``eps_abs``, DAQP's primal
#: feasibility): interior-point optima then hold their objective to about 1e-9.
DEFAULT_EPS = 1e-9


@dataclass(frozen=True, eq=False)
class QuadraticProgram:
    """``min x^T P x / 2 + c^T x``  s.t.  ``A x = b``, ``G x <= h``, ``x_lower <= x <= x_upper``.

    Attributes:
        P: (n, n) positive semi-definite cost (zero: an LP).
        c: (n,) linear cost.
        A, b: equalities (p, n), (p,), or both None.
        G, h: inequalities (q, n), (q,), or both None.
        x_lower, x_upper: variable bounds (n,) (``-inf`` / ``inf`` where there is none),
            or None for no bound on any entry.

    Every array is held as a float array (a list is converted; a float array is the
    caller's own, not copied): a backend copies the data into its solver when it is set
    up, so a later change to these arrays changes no problem already set up.

    Raises:
        ShapeError: an array whose shape does not fit ``P``'s n (or ``A``'s p, ``G``'s q).
        InvalidValueError: a matrix given without its right-hand side, or the reverse.
    """

    P: np.ndarray
    c: np.ndarray
    A: np.ndarray | None = None
    b: np.ndarray | None = None
    G: np.ndarray | None = None
    h: np.ndarray | None = None
    x_lower: np.ndarray | None = None
    x_upper: np.ndarray | None = None

    def __post_init__(self) -> None:
        P = self._float("P")
        if P.ndim != 2 or P.shape[0] != P.shape[1]:
            raise ShapeError("P", P.shape, "(n, n)")
        n = P.shape[0]
        _check_shape("c", self._float("c"), (n,), f"({n},)")
        for matrix, rhs, rows in (("A", "b", "p"), ("G", "h", "q")):
            M, r = getattr(self, matrix), getattr(self, rhs)
            if (M is None) != (r is None):
                missing = rhs if r is None else matrix
                raise InvalidValueError(
                    missing, None, f"an array: {matrix} and {rhs} are given together, or neither"
                )
            if M is not None:
                M = self._float(matrix)
                if M.ndim != 2 or M.shape[1] != n:
                    raise ShapeError(matrix, M.shape, f"({rows}, {n})")
                _check_shape(rhs, self._float(rhs), (M.shape[0],), f"({M.shape[0]},)")
        for bound in ("x_lower", "x_upper"):
            if getattr(self, bound) is not None:
                _check_shape(bound, self._float(bound), (n,), f"({n},)")

    def _float(self, name: str) -> np.ndarray:
        """The field ``name`` as a float array, stored back if it had to be converted."""
        value = getattr(self, name)
        array = np.asarray(value, dtype=float)
        if array is not value:
            object.__setattr__(self, name, array)
        return array

    @property
    def dim(self) -> int:
        """n, the number of unknowns."""
        return self.P.shape[0]


def _check_shape(name: str, array: np.ndarray, shape: tuple[int, ...], expected: str) -> None:
    """Raise :class:`ShapeError` unless ``array`` has ``shape``."""
    if array.shape != shape:
        raise ShapeError(name, array.shape, expected)
