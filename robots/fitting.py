"""Spheres through fingertip centres, and the checks that an object fitted to them is held.

Points p_i (fingertip centres) lie on a sphere about a centre c with every
``|p_i - c| = rho`` (:func:`sphere_through`):

- 2 points: c midway between them, rho = |p_1 - p_2| / 2;
- 3 points: c the centre of the circle through them (in their plane), rho its
  radius (:func:`circle_through`);
- 4 or more: the algebraic least-squares sphere through them (:func:`fit_sphere`).

Fingertip spheres of radius r then touch an object sphere of radius
``R = rho - r`` about c (:func:`object_sphere_radius`). An object that is no
sensible one (an open hand) raises :class:`InvalidValueError`: it must not be
larger than :data:`MAX_SPAN_RATIO` times the largest distance between
fingertips (:func:`check_size`), and the fingertips must lie on it within
:data:`FIT_TOLERANCE` of its size (:func:`check_fit`).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from statics.exceptions import InvalidValueError
from statics.validation import as_array

#: A sphere fit needs this many fingertips.
MIN_SPHERE_POINTS = 4
#: Points whose smallest spread (singular value) is below this fraction of the
#: largest are taken as coplanar (or colinear): no unique sphere passes through them.
PLANARITY_TOLERANCE = 1e-6
#: Largest object diameter (sphere) or gap (box), in units of the largest
#: distance between two fingertips: beyond it the hand is open, not holding.
MAX_SPAN_RATIO = 2.0
#: Largest rms distance [m] of the fingertips from the object's surface, as a
#: fraction of the object's size (radius, or half the gap).
FIT_TOLERANCE = 0.1


def fit_sphere(points: npt.ArrayLike) -> tuple[np.ndarray, float, float]:
    """Algebraic least-squares sphere through ``points`` (k, 3), k >= 4.

    Minimises ``sum_i (2 p_i . c + k - |p_i|^2)^2`` over the centre ``c`` and
    ``k``, with ``R^2 = k + |c|^2`` (the mean of ``|p_i - c|^2``, so never negative).
    Four points fix the sphere through them (:func:`sphere_through_four`, rms 0).
    Otherwise, about the mean m with ``d_i = p_i - m`` (so ``sum_i d_i = 0``, which
    decouples ``k``), ``c = m + D^+ (|d_i|^2 - mean_j |d_j|^2) / 2``: one SVD
    ``D = U S V^T`` of the (k, 3) stack of the ``d_i`` gives both the pseudo-inverse
    ``V S^-1 U^T`` and the spread ``S`` that the planarity test reads.

    Returns:
        centre (3,) [m], radius R [m], rms of ``|p_i - c| - R`` [m].

    Raises:
        ShapeError, NonFiniteError: ``points`` is not a finite (k, 3) array.
        InvalidValueError: fewer than 4 points, or all on one plane or line (smallest
            spread at most :data:`PLANARITY_TOLERANCE` times the largest).
    """
    points = as_array("points", points, (None, 3))
    if len(points) < MIN_SPHERE_POINTS:
        raise InvalidValueError(
            "number of points", len(points), f"at least {MIN_SPHERE_POINTS} for a sphere fit"
        )
    return least_squares_sphere(points)


def least_squares_sphere(points: np.ndarray) -> tuple[np.ndarray, float, float]:
    """:func:`fit_sphere` of a finite (k, 3) array, k >= 4."""
    if len(points) == 4:
        through = sphere_through_four(points)
        if through is not None:
            return through[0], through[1], 0.0
    mean = points.sum(axis=0) / len(points)
    d = points - mean
    U, spread, Vt = np.linalg.svd(d, full_matrices=False)
    if spread[2] <= PLANARITY_TOLERANCE * spread[0]:
        raise InvalidValueError(
            "points",
            points,
            "points not all on one plane or line (through those no sphere is unique); "
            f"spread singular values {spread}",
        )
    half_squares = 0.5 * (d * d).sum(axis=1)
    offset = Vt.T @ ((U.T @ (half_squares - half_squares.sum() / len(points))) / spread)
    squared = ((d - offset) ** 2).sum(axis=1)
    radius = math.sqrt(squared.sum() / len(points))
    residuals = np.sqrt(squared) - radius
    return mean + offset, radius, math.sqrt(residuals @ residuals / len(points))


def sphere_through_four(points: np.ndarray) -> tuple[np.ndarray, float] | None:
    """Centre (3,) and radius of the sphere through four points (4, 3); None unless their
    spread surely passes :func:`fit_sphere`'s planarity test (which then decides).

    With the rows ``e_i = p_i - p_0`` (i = 1, 2, 3) of E, ``2 E (c - p_0) = |e_i|^2`` and
    ``E^-1 = [e_2 x e_3, e_3 x e_1, e_1 x e_2] / det E`` (columns). The scatter
    ``S = D^T D`` of the centred points has ``det S = det(E)^2 / 4`` (Cauchy-Binet)
    and trace ``t = sum_i |e_i|^2 - |sum_i e_i|^2 / 4``; its eigenvalues, the squared
    spreads, have ``s_3^2 / s_1^2 >= 4 det S / t^3`` (``s_1^2 s_2^2 <= t^2 / 4``,
    ``s_1^2 <= t``). So ``det(E)^2 > 2 tol^2 t^3`` passes the test, with a factor 2
    to spare over rounding.
    """
    (ux, uy, uz), (vx, vy, vz), (wx, wy, wz) = (points[1:] - points[0]).tolist()
    ax, ay, az = vy * wz - vz * wy, vz * wx - vx * wz, vx * wy - vy * wx
    bx, by, bz = wy * uz - wz * uy, wz * ux - wx * uz, wx * uy - wy * ux
    cx, cy, cz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
    det = ux * ax + uy * ay + uz * az
    uu, vv, ww = (
        ux * ux + uy * uy + uz * uz,
        vx * vx + vy * vy + vz * vz,
        wx * wx + wy * wy + wz * wz,
    )
    sx, sy, sz = ux + vx + wx, uy + vy + wy, uz + vz + wz
    trace = uu + vv + ww - (sx * sx + sy * sy + sz * sz) / 4.0
    if det * det <= 2.0 * PLANARITY_TOLERANCE**2 * trace**3:
        return None
    scale = 0.5 / det
    offset = (
        scale * (uu * ax + vv * bx + ww * cx),
        scale * (uu * ay + vv * by + ww * cy),
        scale * (uu * az + vv * bz + ww * cz),
    )
    return points[0] + offset, math.sqrt(offset[0] ** 2 + offset[1] ** 2 + offset[2] ** 2)


def circle_through(points: np.ndarray) -> tuple[np.ndarray, float]:
    """Centre (3,) and radius of the circle through three points (3, 3).

    With ``u = b - a``, ``v = c - a`` and ``w = u x v`` the centre is
    ``a + (|u|^2 v - |v|^2 u) x w / (2 |w|^2)``.

    Raises:
        InvalidValueError: the points are (nearly) on one line.
    """
    a, b, c = points
    u, v = b - a, c - a
    w = np.cross(u, v)
    if math.sqrt(w @ w) <= PLANARITY_TOLERANCE * max(u @ u, v @ v):
        raise InvalidValueError("points", points, "three points not on one line")
    offset = np.cross((u @ u) * v - (v @ v) * u, w) / (2.0 * (w @ w))
    return a + offset, math.sqrt(offset @ offset)


def sphere_through(points: np.ndarray) -> tuple[np.ndarray, float, float]:
    """Centre (3,), radius rho [m] and rms residual [m] of the sphere through finite
    ``points`` (k, 3), k >= 2, by the rule of the module docstring (2 points: midway;
    3: their circle; 4 or more: :func:`least_squares_sphere`). The rms is 0 for 2 or 3.

    Raises:
        InvalidValueError: 3 points on one line, or 4 or more on one plane or line.
    """
    if len(points) == 2:
        return points.mean(axis=0), span(points) / 2.0, 0.0
    if len(points) == 3:
        centre, rho = circle_through(points)
        return centre, rho, 0.0
    return least_squares_sphere(points)


def object_sphere_radius(rho: float, rms: float, tip_radius: float, hand_span: float) -> float:
    """Radius ``rho - tip_radius`` [m] of the object touched by fingertip spheres of
    ``tip_radius`` whose centres lie ``rho`` (rms residual ``rms``) from its centre, with
    ``hand_span`` the fingertips' :func:`span` [m].

    Raises:
        InvalidValueError: the radius is not > 0 (the centres are closer to the centre
            than the fingertips' own radius), or the object is not one the hand holds
            (:func:`check_size` of its diameter, :func:`check_fit` against its radius).
    """
    radius = rho - tip_radius
    if radius <= 0.0:
        raise InvalidValueError(
            "object radius",
            radius,
            f"> 0: the fingertip centres lie {rho:.4g} m from the centre, "
            f"within the fingertip radius {tip_radius:.4g} m",
        )
    check_size(2.0 * radius, "object diameter [m]", hand_span)
    check_fit(rms, radius)
    return radius


def fit_object_sphere(
    tip_centres: npt.ArrayLike, tip_radius: float
) -> tuple[np.ndarray, float, float]:
    """The object sphere touched by fingertip spheres of ``tip_radius`` at ``tip_centres``
    (k, 3), k >= 4: :func:`fit_sphere`, then :func:`object_sphere_radius`.

    Returns:
        centre (3,) [m], object radius (fitted radius minus ``tip_radius``) [m], fit rms [m].

    Raises:
        ShapeError, NonFiniteError: ``tip_centres`` is not a finite (k, 3) array.
        InvalidValueError: the fit is degenerate (see :func:`fit_sphere`), the object
            radius is not > 0, or the sphere is not one the hand holds (larger than
            :data:`MAX_SPAN_RATIO` times the tips' span, or tips off it by more than
            :data:`FIT_TOLERANCE` of its radius: an open hand).
    """
    centre, rho, rms = fit_sphere(tip_centres)
    hand_span = span(np.asarray(tip_centres, dtype=float))
    return centre, object_sphere_radius(rho, rms, tip_radius, hand_span), rms


def span(points: np.ndarray) -> float:
    """Largest distance [m] between two of ``points`` (k, 3)."""
    between = points[:, None] - points[None]
    return math.sqrt((between * between).sum(axis=2).max())


def check_size(size: float, what: str, hand_span: float) -> None:
    """Raise unless ``size`` [m] is at most :data:`MAX_SPAN_RATIO` times ``hand_span`` [m],
    the fingertips' :func:`span`."""
    if size > MAX_SPAN_RATIO * hand_span:
        raise InvalidValueError(
            what,
            size,
            f"at most {MAX_SPAN_RATIO:g} x the largest fingertip distance {hand_span:.4g} m: "
            "the fingertips do not enclose an object (is the hand open?)",
        )


def check_fit(rms: float, size: float) -> None:
    """Raise unless the fingertips lie on the object within :data:`FIT_TOLERANCE` of ``size``."""
    if rms > FIT_TOLERANCE * size:
        raise InvalidValueError(
            "fingertip distance from the object surface (rms) [m]",
            rms,
            f"at most {FIT_TOLERANCE:g} x the object size {size:.4g} m: "
            "the fingertips are far from any one surface",
        )
