"""Rigid objects with coal geometry: shapes, mesh files, mass, and distances to them.

A :class:`RigidObject` is a box, sphere, cylinder, capsule or convex hull (of
a vertex array or of a mesh file), as a coal shape in its own frame s
(primitives centred on s; a cylinder or capsule along s's z axis), placed at
``wMs``, with a mass and a centre of mass ``com`` (in s; the centroid unless
given). Its object frame o, the one the statics uses, sits at the centre of
mass with the axes of s: ``wMo = wMs * (I, com)``.

Its queries against another coal geometry g at ``wMg`` are coal's: the
signed distance with witness points and normal (:meth:`RigidObject.proximity`,
a :class:`Proximity`), the collision test within a margin and the contact
patch. Distances between shapes (and the convex hulls) are exact to coal's
GJK tolerance (1e-6 m); on meshes (BVH) coal works triangle by triangle: a
gap is exact, a penetration depth only approximate.
"""

from __future__ import annotations

import enum
import os
from dataclasses import dataclass, field, replace
from pathlib import Path

import coal
import numpy as np
import numpy.typing as npt
import pinocchio as pin
from scipy.spatial import ConvexHull, QhullError

from statics.exceptions import (
    InvalidValueError,
    MeshError,
    PathError,
    ResourceLimitError,
    ShapeError,
    UnknownNameError,
)
from statics.limits import MAX_LENGTH, MAX_LOAD, MAX_MESH_VERTICES
from statics.validation import (
    PoseField,
    as_array,
    as_float_array,
    as_real,
    as_se3,
    frozen_dataclass,
    input_file,
    read_only,
)

#: Density [kg/m^3] used when neither a mass nor a density is given (water).
DEFAULT_DENSITY = 1000.0
#: Shape strings accepted by :meth:`RigidObject.parse`.
SHAPE_SYNTAX = ("sphere:R", "box:X,Y,Z", "cylinder:R,H", "capsule:R,H", "mesh:PATH")


class ShapeKind(enum.Enum):
    """The kind of an object's shape."""

    SPHERE = "sphere"
    BOX = "box"
    CYLINDER = "cylinder"
    CAPSULE = "capsule"
    CONVEX = "convex"


@dataclass(frozen=True)
class Proximity:
    """Signed distance between a robot geometry g and the object, world frame.

    Attributes:
        distance: gap [m] (> 0) or minus the penetration depth (< 0).
        p_robot: (3,) witness point on g [m].
        p_object: (3,) witness point on the object [m].
        normal: (3,) unit normal from g to the object (into the object).
    """

    distance: float
    p_robot: np.ndarray
    p_object: np.ndarray
    normal: np.ndarray


def check_positive(name: str, value: float) -> float:
    """``value`` as a float; :class:`InvalidValueError` unless it is finite and > 0."""
    value = as_real(name, value, "a finite value > 0")
    if value <= 0.0:
        raise InvalidValueError(name, value, "a finite value > 0")
    return value


def _length(name: str, value: float) -> float:
    """A size [m] in (0, :data:`~statics.limits.MAX_LENGTH`]."""
    value = check_positive(name, value)
    if value > MAX_LENGTH:
        raise ResourceLimitError(name, value, f"a size of at most {MAX_LENGTH:g} m")
    return value


def check_vertices(name: str, vertices: np.ndarray) -> np.ndarray:
    """Refuse vertices (N, 3) that are NaN, infinite, beyond :data:`MAX_LENGTH` or too many.

    Run before coal sees them (coal's bounding-volume fit fails on such values).
    """
    if len(vertices) > MAX_MESH_VERTICES:
        raise ResourceLimitError(
            f"number of {name}", len(vertices), f"at most {MAX_MESH_VERTICES} (decimate the mesh)"
        )
    bad_value = ~np.isfinite(vertices)
    if bad_value.any():
        i = int(np.argwhere(bad_value)[0][0])
        raise InvalidValueError(
            f"{name}[{i}]",
            vertices[i],
            f"finite coordinates of at most {MAX_LENGTH:g} m: NaN, or too large (a mesh "
            "reader's 32-bit floats turn coordinates beyond 3.4e38 into inf)",
        )
    too_far = np.abs(vertices).max(axis=1) > MAX_LENGTH
    if too_far.any():
        i = int(np.flatnonzero(too_far)[0])
        raise ResourceLimitError(
            f"{name}[{i}]", vertices[i], f"coordinates of at most {MAX_LENGTH:g} m (too large)"
        )
    return vertices


def _mm(length: float) -> str:
    return f"{1e3 * length:.1f}"


def read_mesh_vertices(path: str | os.PathLike, scale: float = 1.0) -> np.ndarray:
    """The vertices (N, 3) [m] of a mesh file read by coal (assimp), checked.

    The file must be a regular, readable file that parses as a mesh with
    finite vertices within :data:`~statics.limits.MAX_LENGTH` of its origin.
    It is read into axis-aligned bounding boxes, which need no eigen-decomposition
    of the vertices.

    Raises:
        MeshError: missing, not a regular file, unreadable, or not a mesh.
        InvalidValueError, ResourceLimitError: NaN, infinite, huge or too many vertices.
    """
    try:
        checked = input_file("mesh", path)
    except PathError as error:
        raise MeshError(str(path), error.reason) from None
    try:
        mesh = coal.MeshLoader(coal.BV_AABB).load(str(checked), np.full(3, float(scale)))
    except ValueError as error:  # what coal's loader raises on an unreadable file
        raise MeshError(str(path), "coal's mesh loader (assimp) cannot read it") from error
    vertices = np.asarray(mesh.vertices(), dtype=float).reshape(-1, 3)
    if len(vertices) < 3:
        raise MeshError(str(path), f"{len(vertices)} vertices: not a mesh")
    return check_vertices(f"vertices of {checked.name}", vertices)


@frozen_dataclass(eq=False)
class RigidObject:
    """A rigid object: a coal shape, its pose, mass and centre of mass.

    Build one with :meth:`sphere`, :meth:`box`, :meth:`cylinder`,
    :meth:`capsule`, :meth:`convex`, :meth:`from_mesh` or :meth:`parse`.

    Attributes:
        kind: :class:`ShapeKind`.
        size: the defining sizes [m]: sphere ``(R,)``, box ``(X, Y, Z)``
            (full edges), cylinder and capsule ``(R, H)`` (H: length of the
            cylindrical part, along z), convex ``()``.
        geometry: the coal shape, in the shape frame s.
        wMs: shape frame in the world.
        com: (3,) centre of mass in s [m].
        mass: [kg].
        volume: [m^3].
        description: the shape in words.
    """

    kind: ShapeKind
    size: tuple[float, ...]
    geometry: coal.CollisionGeometry
    wMs: PoseField = PoseField()
    com: np.ndarray
    mass: float
    volume: float
    description: str
    _transform: coal.Transform3s = field(init=False, repr=False)

    def __post_init__(self) -> None:
        wMs = self.wMs
        object.__setattr__(self, "com", read_only(self.com))
        object.__setattr__(self, "_transform", coal.Transform3s(wMs.rotation, wMs.translation))

    @classmethod
    def _make(
        cls,
        kind: ShapeKind,
        size: tuple[float, ...],
        geometry: coal.CollisionGeometry,
        description: str,
        wMs: pin.SE3 | npt.ArrayLike | None,
        mass: float | None,
        density: float | None,
        com: npt.ArrayLike | None,
        centroid: npt.ArrayLike = (0.0, 0.0, 0.0),
    ) -> RigidObject:
        volume = float(geometry.computeVolume())
        if mass is not None and density is not None:
            raise InvalidValueError("mass and density", (mass, density), "at most one of them")
        if mass is None:
            density = DEFAULT_DENSITY if density is None else check_positive("density", density)
            mass = volume * density
        mass = as_real("mass", mass, "a finite mass >= 0 [kg]")
        if not 0.0 <= mass <= MAX_LOAD:
            raise InvalidValueError("mass", mass, f"a finite mass in [0, {MAX_LOAD:g}] [kg]")
        com = np.array(centroid if com is None else as_array("com", com, (3,)), dtype=float)
        return cls(
            kind=kind,
            size=size,
            geometry=geometry,
            wMs=pin.SE3.Identity() if wMs is None else wMs,
            com=com,
            mass=mass,
            volume=volume,
            description=description,
        )

    @classmethod
    def sphere(
        cls,
        radius: float,
        wMs: pin.SE3 | npt.ArrayLike | None = None,
        *,
        mass: float | None = None,
        density: float | None = None,
        com: npt.ArrayLike | None = None,
    ) -> RigidObject:
        """A sphere of ``radius`` [m] centred on s.

        ``mass`` [kg] or ``density`` [kg/m^3] (default :data:`DEFAULT_DENSITY`);
        ``com`` in s (default the centre). The same keywords for every shape.
        """
        r = _length("radius", radius)
        return cls._make(
            ShapeKind.SPHERE,
            (r,),
            coal.Sphere(r),
            f"sphere r = {_mm(r)} mm",
            wMs,
            mass,
            density,
            com,
        )

    @classmethod
    def box(
        cls,
        size: npt.ArrayLike,
        wMs: pin.SE3 | npt.ArrayLike | None = None,
        *,
        mass: float | None = None,
        density: float | None = None,
        com: npt.ArrayLike | None = None,
    ) -> RigidObject:
        """A box centred on s with full edges ``size = (X, Y, Z)`` [m] along s's axes."""
        x, y, z = (_length(f"box size[{i}]", v) for i, v in enumerate(as_array("size", size, (3,))))
        return cls._make(
            ShapeKind.BOX,
            (x, y, z),
            coal.Box(x, y, z),
            f"box {_mm(x)} x {_mm(y)} x {_mm(z)} mm",
            wMs,
            mass,
            density,
            com,
        )

    @classmethod
    def cylinder(
        cls,
        radius: float,
        height: float,
        wMs: pin.SE3 | npt.ArrayLike | None = None,
        *,
        mass: float | None = None,
        density: float | None = None,
        com: npt.ArrayLike | None = None,
    ) -> RigidObject:
        """A cylinder of ``radius`` and ``height`` [m] along s's z axis, centred on s."""
        r, h = _length("radius", radius), _length("height", height)
        return cls._make(
            ShapeKind.CYLINDER,
            (r, h),
            coal.Cylinder(r, h),
            f"cylinder r = {_mm(r)} mm, h = {_mm(h)} mm",
            wMs,
            mass,
            density,
            com,
        )

    @classmethod
    def capsule(
        cls,
        radius: float,
        height: float,
        wMs: pin.SE3 | npt.ArrayLike | None = None,
        *,
        mass: float | None = None,
        density: float | None = None,
        com: npt.ArrayLike | None = None,
    ) -> RigidObject:
        """A capsule: cylinder of ``radius``, ``height`` [m] along z with half-sphere caps."""
        r, h = _length("radius", radius), _length("height", height)
        return cls._make(
            ShapeKind.CAPSULE,
            (r, h),
            coal.Capsule(r, h),
            f"capsule r = {_mm(r)} mm, h = {_mm(h)} mm",
            wMs,
            mass,
            density,
            com,
        )

    @classmethod
    def convex(
        cls,
        vertices: npt.ArrayLike,
        wMs: pin.SE3 | npt.ArrayLike | None = None,
        *,
        mass: float | None = None,
        density: float | None = None,
        com: npt.ArrayLike | None = None,
        description: str | None = None,
    ) -> RigidObject:
        """The convex hull of ``vertices`` (N, 3) [m], given in s (qhull through scipy).

        Raises:
            InvalidValueError: fewer than 4 vertices, or all on one plane.
        """
        points = as_float_array("vertices", vertices)
        if points.ndim != 2 or points.shape[1] != 3:
            raise ShapeError("vertices", points.shape, "(N, 3)")
        points = check_vertices("vertices", points)
        allowed = "at least 4 vertices, not all on one plane"
        if len(points) < 4:
            raise InvalidValueError("number of vertices", len(points), allowed)
        try:
            hull = ConvexHull(points)
        except QhullError as error:
            raise InvalidValueError("vertices", points, f"{allowed} ({error})") from None
        index = {v: i for i, v in enumerate(hull.vertices)}
        corners = points[hull.vertices]
        triangles = coal.StdVec_Triangle()
        for simplex, plane in zip(hull.simplices, hull.equations):
            a, b, c = (index[v] for v in simplex)
            outward = np.cross(corners[b] - corners[a], corners[c] - corners[a]) @ plane[:3] > 0.0
            triangles.append(coal.Triangle(a, b, c) if outward else coal.Triangle(a, c, b))
        stored = coal.StdVec_Vec3s()
        for corner in corners:
            stored.append(corner)
        geometry = coal.Convex(stored, triangles)
        text = description or f"convex hull of {len(points)} vertices"
        return cls._make(
            ShapeKind.CONVEX, (), geometry, text, wMs, mass, density, com, geometry.computeCOM()
        )

    @classmethod
    def from_mesh(
        cls,
        path: str | Path,
        wMs: pin.SE3 | npt.ArrayLike | None = None,
        *,
        scale: float = 1.0,
        mass: float | None = None,
        density: float | None = None,
        com: npt.ArrayLike | None = None,
    ) -> RigidObject:
        """The convex hull of the vertices of a mesh file (read by coal), scaled by ``scale``.

        Raises:
            MeshError: the file is missing, unreadable, or has fewer than 4 vertices.
        """
        path = Path(path)
        scale = check_positive("scale", scale)
        vertices = read_mesh_vertices(path, scale)
        if len(vertices) < 4:
            raise MeshError(str(path), f"{len(vertices)} vertices (a solid needs at least 4)")
        description = f"convex hull of mesh {path.name}"
        return cls.convex(
            vertices, wMs, mass=mass, density=density, com=com, description=description
        )

    @classmethod
    def parse(
        cls,
        spec: str,
        wMs: pin.SE3 | npt.ArrayLike | None = None,
        *,
        mass: float | None = None,
        density: float | None = None,
    ) -> RigidObject:
        """An object from a string: ``sphere:R``, ``box:X,Y,Z``, ``cylinder:R,H``,
        ``capsule:R,H`` (sizes in m) or ``mesh:PATH``.

        Raises:
            UnknownNameError: the shape name is not one of those.
            InvalidValueError: wrong number of sizes, a size not a number or not > 0.
            MeshError: the mesh file cannot be read.
        """
        kind, colon, arguments = str(spec).partition(":")
        kind = kind.strip().lower()
        counts = {"sphere": 1, "box": 3, "cylinder": 2, "capsule": 2}
        if kind not in [*counts, "mesh"]:
            raise UnknownNameError("object shape", kind, [*counts, "mesh"])
        syntax = "one of " + ", ".join(SHAPE_SYNTAX) + " (sizes in m)"
        if not colon or not arguments.strip():
            raise InvalidValueError("object shape", spec, syntax)
        if kind == "mesh":
            return cls.from_mesh(arguments.strip(), wMs, mass=mass, density=density)
        try:
            sizes = [float(value) for value in arguments.split(",")]
        except ValueError:
            raise InvalidValueError("object shape", spec, syntax) from None
        if len(sizes) != counts[kind]:
            raise InvalidValueError("object shape", spec, syntax)
        if kind == "box":
            return cls.box(sizes, wMs, mass=mass, density=density)
        return getattr(cls, kind)(*sizes, wMs, mass=mass, density=density)

    @property
    def wMo(self) -> pin.SE3:
        """Object frame (at the centre of mass, axes of s) in the world."""
        return self.wMs * pin.SE3(np.eye(3), self.com)

    def moved_to(self, wMo: pin.SE3 | npt.ArrayLike) -> RigidObject:
        """The same object with its object frame (centre of mass) at ``wMo``."""
        wMo = as_se3("wMo", wMo)
        return replace(self, wMs=wMo * pin.SE3(np.eye(3), -self.com))

    def _query(self, wMg: pin.SE3) -> tuple[coal.Transform3s, coal.Transform3s]:
        return coal.Transform3s(wMg.rotation, wMg.translation), self._transform

    def proximity(self, geometry: coal.CollisionGeometry, wMg: pin.SE3) -> Proximity:
        """Signed distance, witness points and normal from ``geometry`` at ``wMg`` to the object."""
        result = coal.DistanceResult()
        tf_g, tf_o = self._query(wMg)
        coal.distance(geometry, tf_g, self.geometry, tf_o, coal.DistanceRequest(), result)
        return Proximity(
            float(result.min_distance),
            read_only(result.getNearestPoint1()),
            read_only(result.getNearestPoint2()),
            read_only(result.normal),
        )

    def collides(self, geometry: coal.CollisionGeometry, wMg: pin.SE3, margin: float) -> bool:
        """Whether ``geometry`` at ``wMg`` is within ``margin`` [m] of the object (coal collide)."""
        request = coal.CollisionRequest()
        request.security_margin = margin
        tf_g, tf_o = self._query(wMg)
        return bool(
            coal.collide(geometry, tf_g, self.geometry, tf_o, request, coal.CollisionResult())
        )

    def contact_patch(
        self, geometry: coal.CollisionGeometry, wMg: pin.SE3, margin: float
    ) -> np.ndarray:
        """Points (k, 3) on the object of coal's contact patch with ``geometry`` at ``wMg``.

        The patch is the polygon where two flat faces meet (a single point on a
        curved surface), for pairs within ``margin`` [m]; (0, 3) when coal finds none.
        """
        request = coal.CollisionRequest()
        request.security_margin = margin
        request.enable_contact = True
        result = coal.CollisionResult()
        tf_g, tf_o = self._query(wMg)
        if not coal.collide(geometry, tf_g, self.geometry, tf_o, request, result):
            return np.zeros((0, 3))
        patches = coal.ContactPatchResult()
        coal.computeContactPatch(
            geometry, tf_g, self.geometry, tf_o, result, coal.ContactPatchRequest(), patches
        )
        if patches.numContactPatches() == 0:
            return np.zeros((0, 3))
        patch = patches.getContactPatch(0)
        return np.array([patch.getPointShape2(k) for k in range(patch.size())]).reshape(-1, 3)
