"""Friction cones: exact membership, margins, and polyhedral approximations.

Exact cones (Murray, Li and Sastry 1994, section 5.2), for ``f`` in the contact basis:

- frictionless: ``f_z >= 0``;
- point with friction: ``||f_t|| <= mu f_z``;
- soft finger: ``||f_t|| <= mu f_z`` and ``|m_z| <= gamma f_z`` (a product);
- elliptic soft finger: ``||f_t||^2 / mu^2 + m_z^2 / gamma^2 <= f_z^2``, the
  coupled cone of MuJoCo's condim-4 contacts, a common approximation of the
  limit surface of a soft contact.

Each cone is ``{f : f_z >= load(f)}`` with the friction *load* [N]
``max(||f_t|| / mu, |m_z| / gamma)`` (soft), ``||f_t|| / mu`` (point) or
``sqrt(||f_t||^2 / mu^2 + m_z^2 / gamma^2)`` (elliptic). The *margin* of a
force is its normal-force slack ``f_z - load(f)`` [N]: the largest ``s`` such
that ``f - s e_z`` is still in the cone; positive inside, zero on the
boundary, negative outside. The friction use is ``load(f) / f_z``.

Polyhedral approximations with n edges replace the friction disc of radius
``mu f_z`` by a regular n-gon whose vertices sit at angles ``2 pi j / n``:

- ``inner`` (default, conservative): vertices on the circle; the apothem is
  ``mu cos(pi / n)``, so friction is under-estimated by at most a factor
  ``cos(pi / n)`` (7.6 % for n = 8);
- ``outer``: faces tangent to the circle (vertex radius ``mu / cos(pi/n)``),
  over-estimating friction by at most ``1 / cos(pi / n)``.

The soft-finger cone is a product (disc x interval), so its approximation has
the 2n edges ``(rho cos t_j, rho sin t_j, 1, +-gamma)``; the torsion limits
are exact in both approximations.

The elliptic cone's section at ``f_z = 1`` is the unit ball in the scaled
coordinates ``u = (f_x / mu, f_y / mu, m_z / gamma)``. Its approximations
start from a point set P on the unit sphere: the two poles and rings of n
points at longitudes ``2 pi j / n`` and latitudes ``2 pi i / n`` (|latitude| <
90 deg). ``inner`` is the convex hull of P (edges on the exact cone);
``outer`` is the intersection of the planes tangent to the sphere at P. The
hull's facets have distances ``b_k <= 1`` from the centre; with
``rho = min b_k`` (the hull's inradius, its circumradius being 1), polar
duality gives ``rho B <= hull(P) <= B <= tangent polytope <= B / rho``. Both
sections at ``m_z = 0`` are the n-gons above.

Every approximation satisfies, for its :attr:`PolyhedralCone.radius_ratio`
``rho`` (``cos(pi / n)`` for the disc models): inner ``rho K <= K_poly <= K``,
outer ``K <= K_poly <= K / rho``, K being the exact friction section. Hence,
for the polyhedral load (``f_z`` minus the polyhedral margin) and a force
with ``f_z >= 0``: ``load <= load_inner <= load / rho`` and
``rho load <= load_outer <= load``, so
``margin_inner <= margin <= margin_outer`` and the polyhedral margins lie
within ``(1 / rho - 1) load`` and ``(1 - rho) load`` of the exact one.

Each cone comes in span form ``f = F a``, ``a >= 0`` and face form
``H f <= 0``, where every face row is scaled so that its ``f_z`` coefficient
is -1; the polyhedral margin is then ``-max(H f)``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.spatial import ConvexHull

from statics.choices import Choice
from statics.exceptions import InvalidValueError, NonFiniteError, ResourceLimitError, ShapeError
from statics.limits import MAX_EDGES
from statics.model.contacts import ContactModel, check_friction
from statics.validation import as_float_array, as_int, as_real

#: Default number of edges of the polyhedral friction disc.
DEFAULT_EDGES = 8
#: Friction loads below this [N] count as zero (an unloaded contact uses no friction).
ZERO_FORCE = 1e-9


class ConeApproximation(Choice):
    """How the friction cones are posed: a polyhedral approximation, or the exact cones
    (second-order cones: :func:`exact_cone`)."""

    INNER = "inner"
    OUTER = "outer"
    EXACT = "exact"

    @property
    def polyhedral(self) -> bool:
        """Whether the cones are polygons (faces and edges), not the exact ones."""
        return self is not ConeApproximation.EXACT


@dataclass(frozen=True, eq=False)
class ExactCone:
    """A contact's exact friction cone as conic rows of its force ``f`` (d,):
    ``nonneg @ f >= 0`` and, for each ``M`` of ``second_order``, ``M @ f`` in the
    second-order cone ``{u : u_0 >= ||(u_1, ...)||}`` (read-only arrays)."""

    nonneg: np.ndarray
    second_order: tuple[np.ndarray, ...]


def _elliptic_rows(mu: float, gamma: float) -> np.ndarray:
    """``(f_z, f_x / mu, f_y / mu, m_z / gamma)`` as rows over ``(f_x, f_y, f_z, m_z)``."""
    rows = np.zeros((4, 4))
    rows[0, 2], rows[1, 0], rows[2, 1], rows[3, 3] = 1.0, 1.0 / mu, 1.0 / mu, 1.0 / gamma
    return rows


@functools.lru_cache(maxsize=64)
def exact_cone(model: ContactModel, mu: float, gamma: float) -> ExactCone:
    """The exact cone of the module docstring for checked coefficients: ``f_z >= 0``
    (frictionless); ``(mu f_z, f_x, f_y)`` in Q^3 (point; soft, with ``gamma f_z -+ m_z
    >= 0``); ``(f_z, f_x / mu, f_y / mu, m_z / gamma)`` in Q^4 (elliptic)."""
    nonneg: list[list[float]] = []
    second: list[np.ndarray] = []
    if model is ContactModel.FRICTIONLESS:
        nonneg = [[1.0]]
    elif model is ContactModel.RIGID:
        pass  # any wrench
    elif model is ContactModel.SOFT_FINGER_ELLIPTIC:
        second = [_elliptic_rows(mu, gamma)]
    else:
        d = model.dim
        disc = np.zeros((3, d))
        disc[0, 2], disc[1, 0], disc[2, 1] = mu, 1.0, 1.0
        second = [disc]
        if model.has_torsion:
            nonneg = [[0.0, 0.0, gamma, -1.0], [0.0, 0.0, gamma, 1.0]]
    rows = np.array(nonneg, dtype=float).reshape(-1, model.dim)
    blocks = tuple(np.array(M, dtype=float) for M in second)
    for array in (rows, *blocks):
        array.flags.writeable = False
    return ExactCone(rows, blocks)


def _forces(f: npt.ArrayLike, model: ContactModel) -> np.ndarray:
    f = as_float_array("f", f)
    if f.shape[-1:] != (model.dim,):
        raise ShapeError("f", f.shape, f"(..., {model.dim}) for a {model.value!r} contact")
    if not np.isfinite(f).all():
        raise NonFiniteError("f", f)
    return f


def check_edges(edges: int) -> int:
    """``edges`` as an int in [3, :data:`~statics.limits.MAX_EDGES`].

    Raises:
        InvalidValueError: not an integer >= 3.
        ResourceLimitError: more than ``MAX_EDGES`` (see :mod:`statics.limits`).
    """
    n = as_int("edges", edges, 3)
    if n > MAX_EDGES:
        raise ResourceLimitError(
            "edges",
            n,
            f"at most {MAX_EDGES}: faces and the epsilon search grow with the edges, and "
            f"{MAX_EDGES} edges approximate the friction disc to 0.12 %",
        )
    return n


def _ratio(numerator: np.ndarray, coefficient: float) -> np.ndarray:
    """``numerator / coefficient`` with 0/0 = 0 (a zero coefficient allows nothing)."""
    if coefficient > 0.0:
        return numerator / coefficient
    return np.where(numerator > 0.0, np.inf, 0.0)


def friction_loads(f: np.ndarray, model: ContactModel, mu: float, gamma: float) -> np.ndarray:
    """The normal force [N] the friction components of forces ``f`` (..., d) need (the
    module's ``load(f)``), for checked ``mu`` and ``gamma``."""
    if model in (ContactModel.FRICTIONLESS, ContactModel.RIGID):
        return np.zeros(f.shape[:-1])
    load = _ratio(np.hypot(f[..., 0], f[..., 1]), mu)
    if model is ContactModel.SOFT_FINGER:
        load = np.maximum(load, _ratio(np.abs(f[..., 3]), gamma))
    elif model is ContactModel.SOFT_FINGER_ELLIPTIC:
        load = np.hypot(load, _ratio(np.abs(f[..., 3]), gamma))
    return load


def cone_margin(
    f: npt.ArrayLike, model: ContactModel | str, mu: float, gamma: float = 0.0
) -> np.ndarray:
    """Signed normal-force slack [N] of ``f (..., d)`` in the exact cone (> 0 inside)."""
    model = ContactModel.parse(model)
    f = _forces(f, model)
    mu, gamma = check_friction(model, mu, gamma)
    if not model.has_cone:  # a rigid attachment never slips
        return np.full(f.shape[:-1], np.inf)
    return f[..., model.normal_index] - friction_loads(f, model, mu, gamma)


def in_cone(
    f: npt.ArrayLike,
    model: ContactModel | str,
    mu: float,
    gamma: float = 0.0,
    tol: float = 1e-9,
) -> np.ndarray:
    """Whether ``f (..., d)`` lies in the exact cone, up to a margin of ``-tol`` [N]."""
    tol = as_real("tol", tol, "a finite tolerance >= 0 [N]")
    if tol < 0.0:
        raise InvalidValueError("tol", tol, "a finite tolerance >= 0 [N]")
    return cone_margin(f, model, mu, gamma) >= -tol


def friction_utilisation(
    f: npt.ArrayLike, model: ContactModel | str, mu: float, gamma: float = 0.0
) -> np.ndarray:
    """``load(f) / f_z``: 0 = no friction used, 1 = slipping.

    ``load`` is ``max(||f_t|| / mu, |m_z| / gamma)`` for soft fingers and
    ``sqrt(||f_t||^2 / mu^2 + m_z^2 / gamma^2)`` for elliptic ones (see the module).

    Frictionless contacts, and friction loads below :data:`ZERO_FORCE`, give 0;
    a friction load with ``f_z <= 0`` gives inf.
    """
    model = ContactModel.parse(model)
    f = _forces(f, model)
    load = friction_loads(f, model, *check_friction(model, mu, gamma))
    f_n = f[..., model.normal_index]
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(load > ZERO_FORCE, np.where(f_n > 0.0, load / f_n, np.inf), 0.0)


@dataclass(frozen=True)
class PolyhedralCone:
    """Polyhedral approximation of one contact's friction cone.

    Attributes:
        model, mu, gamma: the exact cone approximated.
        edges: n, the number of polygon vertices of the friction disc (for the
            elliptic cone, of each ring of its point set).
        approximation: ``INNER`` or ``OUTER``.
        span: generators ``F`` (d x g, read-only): ``f = F a``, ``a >= 0``.
        faces: ``H`` (h x d, read-only): ``H f <= 0``, each row with -1 at ``f_z``.
        radius_ratio: rho in (0, 1], inradius over circumradius of the
            polyhedral friction section: inner ``rho K <= K_poly <= K``, outer
            ``K <= K_poly <= K / rho`` (see the module for the margin bounds).

    ``vertex_radius``, ``apothem`` and ``friction_radius`` describe the
    friction disc, the section ``m_z = 0`` for the soft-finger models.
    """

    model: ContactModel
    mu: float
    gamma: float
    edges: int
    approximation: ConeApproximation
    span: np.ndarray
    faces: np.ndarray
    radius_ratio: float

    @property
    def vertex_radius(self) -> float:
        """Radius of the polygon's vertices per unit normal force (``mu`` for inner)."""
        if self.approximation is ConeApproximation.INNER:
            return self.mu
        return self.mu / np.cos(np.pi / self.edges)

    @property
    def apothem(self) -> float:
        """Smallest friction radius per unit normal force (``mu cos(pi/n)`` for inner)."""
        return self.vertex_radius * np.cos(np.pi / self.edges)

    def friction_radius(self, direction: npt.ArrayLike) -> float:
        """Effective friction coefficient along a tangent direction ``(2,)`` in the contact frame.

        The distance from the axis to the polygon's boundary along the
        direction, per unit normal force.
        """
        d = as_float_array("direction", direction)
        if d.shape != (2,) or not np.isfinite(d).all() or not np.linalg.norm(d) > 0.0:
            raise InvalidValueError("direction", d, "a non-zero tangent 2-vector")
        d = d / np.linalg.norm(d)
        face_angles = 2.0 * np.pi * np.arange(self.edges) / self.edges + np.pi / self.edges
        normals = np.stack([np.cos(face_angles), np.sin(face_angles)], axis=1)
        return float(self.apothem / np.max(normals @ d))

    def margin(self, f: npt.ArrayLike) -> np.ndarray:
        """Normal-force slack [N] of ``f (..., d)`` in the polyhedral cone: ``-max(H f)``."""
        f = _forces(f, self.model)
        return -np.max(f @ self.faces.T, axis=-1)


def polyhedral_cone(
    model: ContactModel | str,
    mu: float,
    gamma: float = 0.0,
    edges: int = DEFAULT_EDGES,
    approximation: ConeApproximation | str = ConeApproximation.INNER,
) -> PolyhedralCone:
    """The polyhedral cone with ``edges`` polygon vertices (cached; arrays are read-only).

    Raises:
        InvalidValueError: ``edges`` not an integer >= 3, or bad friction coefficients.
        ResourceLimitError: more than :data:`~statics.limits.MAX_EDGES` edges.
    """
    model = ContactModel.parse(model)
    mu, gamma = check_friction(model, mu, gamma)
    edges = check_edges(edges)
    approximation = ConeApproximation.parse(approximation)
    if not approximation.polyhedral:
        raise InvalidValueError("approximation", approximation.value, "'inner' or 'outer'")
    if model is ContactModel.FRICTIONLESS:
        mu = gamma = 0.0
    elif model is ContactModel.POINT:
        gamma = 0.0
    return _build_cone(model, mu, gamma, int(edges), approximation)


@functools.lru_cache(maxsize=32)
def unit_ball_polytopes(n: int) -> tuple[np.ndarray, np.ndarray, float]:
    """The elliptic cone's point set P on the unit sphere and its hull (module docstring).

    Returns:
        points (N, 3) (P), facets (K, 3): ``c_k`` with hull(P) = ``{u : c_k . u <= 1}``
        (``c_k = a_k / b_k``, also the vertices of the tangent polytope), and
        the inradius ``rho = min b_k``. Read-only; coplanar hull facets merged.
    """
    step = 2.0 * np.pi / n
    longitudes = step * np.arange(n)
    latitudes = step * np.arange(-(n // 4), n // 4 + 1)
    latitudes = latitudes[np.abs(latitudes) < 0.5 * np.pi - 1e-9]
    lon, lat = np.meshgrid(longitudes, latitudes)
    ring_points = np.stack([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)])
    poles = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]])
    points = np.vstack([ring_points.reshape(3, -1).T, poles])
    equations = ConvexHull(points).equations  # a_k . u - b_k <= 0, |a_k| = 1
    facets = np.unique(np.round(equations[:, :3] / -equations[:, 3:], 12), axis=0)
    rho = float(np.min(-equations[:, 3]))
    for array in (points, facets):
        array.flags.writeable = False
    return points, facets, rho


def _elliptic_cone(
    mu: float, gamma: float, n: int, approximation: ConeApproximation
) -> tuple[np.ndarray, np.ndarray, float]:
    """Span and faces of the elliptic cone's polyhedral approximation, and its ratio rho.

    In ``u = (f_x / mu, f_y / mu, m_z / gamma)`` the inner section has
    vertices P and faces ``c_k . u <= f_z``; the outer one has vertices ``c_k``
    and faces ``p . u <= f_z`` (polar duality).
    """
    points, facets, rho = unit_ball_polytopes(n)
    vertices, normals = (
        (points, facets)
        if approximation is ConeApproximation.INNER
        else (
            facets,
            points,
        )
    )
    scale = np.array([mu, mu, gamma])
    span = np.vstack([(vertices * scale)[:, :2].T, np.ones(len(vertices)), gamma * vertices[:, 2]])
    rows = normals / scale
    faces = np.column_stack([rows[:, :2], -np.ones(len(normals)), rows[:, 2]])
    return span, faces, rho


@functools.lru_cache(maxsize=256)
def _build_cone(
    model: ContactModel, mu: float, gamma: float, n: int, approximation: ConeApproximation
) -> PolyhedralCone:
    ratio = np.cos(np.pi / n)
    if model is ContactModel.FRICTIONLESS:
        span, faces, ratio = np.ones((1, 1)), -np.ones((1, 1)), 1.0
    elif model is ContactModel.RIGID:  # every wrench: +-e_i, no face
        span, faces, ratio = np.hstack([np.eye(6), -np.eye(6)]), np.zeros((0, 6)), 1.0
    elif model is ContactModel.SOFT_FINGER_ELLIPTIC:
        span, faces, ratio = _elliptic_cone(mu, gamma, n, approximation)
    else:
        rho = mu if approximation is ConeApproximation.INNER else mu / np.cos(np.pi / n)
        apothem = rho * np.cos(np.pi / n)
        t = 2.0 * np.pi * np.arange(n) / n
        disc_span = np.stack([rho * np.cos(t), rho * np.sin(t), np.ones(n)])
        u = t + np.pi / n
        disc_faces = np.stack([np.cos(u) / apothem, np.sin(u) / apothem, -np.ones(n)], axis=1)
        if model is ContactModel.POINT:
            span, faces = disc_span, disc_faces
        else:
            torsion = np.concatenate([np.full(n, gamma), np.full(n, -gamma)])[None]
            span = np.vstack([np.tile(disc_span, 2), torsion])
            torsion_faces = np.array(
                [[0.0, 0.0, -1.0, 1.0 / gamma], [0.0, 0.0, -1.0, -1.0 / gamma]]
            )
            faces = np.vstack([np.hstack([disc_faces, np.zeros((n, 1))]), torsion_faces])
    span.flags.writeable = False
    faces.flags.writeable = False
    return PolyhedralCone(model, mu, gamma, n, approximation, span, faces, float(ratio))
