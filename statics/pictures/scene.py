"""Meshcat scenes of grasps: robots, objects, contact frames, cones, arrows, labels, legend.

:class:`Scene` draws grasps in a scene kept in this process
(:class:`~statics.pictures.window.InProcessWindow`, saved as one static HTML
page that needs no network), or in any ``meshcat.Visualizer`` the user has
(connected to a meshcat server, or in Jupyter): robots, objects, contact
frames, friction cones, force and torque arrows, markers, contact labels and
a legend (those two in the static page only). Robot meshes are named as
Pinocchio's ``MeshcatVisualizer`` names them (``<robot>/visuals/<geometry>``),
and :meth:`Scene.move_robot` moves and recolours a robot without sending its
meshes again.

Colours are RGB triples in [0, 1] (:mod:`statics.pictures.colors`). Poses
``wMx`` are ``pin.SE3`` (or 4x4 matrices) of frame x in the world frame w.
Lengths in m, forces in N, moments in N m.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import meshcat
import meshcat.geometry as mg
import numpy as np
import numpy.typing as npt
import pinocchio as pin
from pinocchio.visualize import MeshcatVisualizer

from statics.exceptions import InvalidValueError, UnknownNameError
from statics.geometry import read_mesh_vertices
from statics.pictures.colors import NEUTRAL_COLOR, Color, as_rgb, hex_code, material
from statics.pictures.meshes import ShadedMeshGeometry, shaded_mesh
from statics.pictures.overlay import legend_html, with_overlays
from statics.pictures.window import InProcessWindow
from statics.validation import as_array, as_se3, freeze, output_path, write_atomic

#: Vertical field of view of the camera [deg] (meshcat's default is 75).
CAMERA_FOV_DEG = 40.0
#: The scene's groups, in the order of the ``Scene.add_*`` methods that draw an item
#: ``name`` at ``<group>/<name>``: object, polytope, contact frame, friction cone, force
#: arrow, torque arrow, marker, dashed line, label.
GROUPS = (
    "objects",
    "polytopes",
    "frames",
    "cones",
    "forces",
    "torques",
    "markers",
    "lines",
    "labels",
)
#: Faces of a polytope drawn in :meth:`Scene.add_polytope` meeting at more than this
#: angle [deg] get an edge line (coplanar triangles of one facet never do).
CREASE_DEG = 20.0
#: A polytope of more edge lines than this is drawn shaded only: the lines of a hull
#: of many small facets would hide what is inside it.
MAX_EDGE_LINES = 200
#: Dashes of a dashed line, and the fraction of each period that is drawn.
DASHES, DASH_FILL = 9, 0.55

_CONE_SIDES = 48
_MESH_LOADERS = {
    ".dae": mg.DaeMeshGeometry.from_file,
    ".obj": mg.ObjMeshGeometry.from_file,
    ".stl": mg.StlMeshGeometry.from_file,
}


def _positive(name: str, value: float) -> float:
    value = float(as_array(name, value, ()))
    if value <= 0.0:
        raise InvalidValueError(name, value, "a positive number")
    return value


def _y_to(direction: np.ndarray, origin: np.ndarray) -> np.ndarray:
    """4x4 pose with its y axis (three.js cylinders' axis) along ``direction``."""
    H = np.eye(4)
    H[:3, :3] = pin.Quaternion.FromTwoVectors(np.array([0.0, 1.0, 0.0]), direction).matrix()
    H[:3, 3] = origin
    return H


def _cone_mesh(radius: float, height: float, sides: int) -> mg.TriangularMeshGeometry:
    """Lateral surface of a cone or pyramid: apex at 0, base ring at z = height.

    Ring vertex j sits at angle ``2 pi j / sides``.
    """
    t = 2 * np.pi * np.arange(sides) / sides
    ring = np.column_stack([radius * np.cos(t), radius * np.sin(t), np.full(sides, height)])
    j = np.arange(sides)
    faces = np.column_stack([np.zeros(sides, dtype=int), 1 + j, 1 + (j + 1) % sides])
    return mg.TriangularMeshGeometry(np.vstack([np.zeros(3), ring]), faces)


def _outward(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """The triangles of a convex hull (qhull orients them arbitrarily) wound so that
    each normal points away from the centroid of the hull's vertices, an inside point."""
    a, b, c = (vertices[triangles[:, k]] for k in range(3))
    inside = vertices[np.unique(triangles)].mean(axis=0)
    inward = np.einsum("ij,ij->i", np.cross(b - a, c - a), a - inside) < 0.0
    return np.where(inward[:, None], triangles[:, [0, 2, 1]], triangles)


def _crease_edges(vertices: np.ndarray, triangles: np.ndarray, crease_deg: float) -> np.ndarray:
    """The edges (e, 2) of a triangulated surface, its triangles wound alike, where they
    meet at more than ``crease_deg``, and its border edges (of one triangle)."""
    a, b, c = (vertices[triangles[:, k]] for k in range(3))
    n = np.cross(b - a, c - a)
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    pairs = np.sort(triangles[:, [[0, 1], [1, 2], [2, 0]]].reshape(-1, 2), axis=1)
    owner = np.repeat(np.arange(len(triangles)), 3)
    edges, inverse, count = np.unique(pairs, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.ravel()
    order = np.argsort(inverse, kind="stable")
    first = np.cumsum(count) - count  # each edge's first and last owner, in ``order``
    t1, t2 = owner[order[first]], owner[order[first + count - 1]]
    keep = (count != 2) | (np.einsum("ij,ij->i", n[t1], n[t2]) < np.cos(np.radians(crease_deg)))
    return edges[keep]


def _triangles(geometry: Any) -> tuple[np.ndarray, np.ndarray] | None:
    """Vertices (n, 3) [m] and faces (m, 3) of a coal mesh; None for a primitive shape."""
    if not hasattr(geometry, "tri_indices") or geometry.num_tris == 0:
        return None
    triangles = [geometry.tri_indices(i) for i in range(geometry.num_tris)]
    faces = np.array([[t[0], t[1], t[2]] for t in triangles], dtype=np.int64)
    return np.asarray(geometry.vertices(), dtype=float), faces.reshape(-1, 3)


class _Robot:
    """What a scene keeps of a robot it drew: enough to move and recolour it."""

    def __init__(self, model: pin.Model, visual_model: pin.GeometryModel, viz: MeshcatVisualizer):
        self.model, self.visual_model, self.viz = model, visual_model, viz
        self.data, self.visual_data = model.createData(), visual_model.createData()
        self.colors: dict[str, np.ndarray] = {}

    def node(self, g: pin.GeometryObject) -> str:
        return self.viz.getViewerNodeName(g, pin.GeometryType.VISUAL)

    def display(self, viewer: meshcat.Visualizer, q: np.ndarray) -> None:
        """Set every geometry's transform at ``q``, as Pinocchio's ``display`` does."""
        pin.updateGeometryPlacements(self.model, self.data, self.visual_model, self.visual_data, q)
        for g, wMg in zip(self.visual_model.geometryObjects, self.visual_data.oMg):
            viewer[self.node(g)].set_transform(wMg.homogeneous @ np.diag([*g.meshScale, 1.0]))

    def geometry_color(self, g: pin.GeometryObject, colors: Mapping[str, np.ndarray]) -> np.ndarray:
        link, joint = self.model.frames[g.parentFrame].name, self.model.names[g.parentJoint]
        return colors.get(link, colors.get(joint, as_rgb("NEUTRAL_COLOR", NEUTRAL_COLOR)))

    def check_colors(self, link_colors: Mapping[str, Color] | None) -> dict[str, np.ndarray]:
        colors = {key: as_rgb(f"link_colors[{key!r}]", c) for key, c in (link_colors or {}).items()}
        names = {self.model.frames[g.parentFrame].name for g in self.visual_model.geometryObjects}
        names |= {self.model.names[g.parentJoint] for g in self.visual_model.geometryObjects}
        for key in colors:
            if key not in names:
                raise UnknownNameError("link or joint", key, sorted(names))
        return colors


class Scene:
    """A meshcat scene of a grasp: static HTML by default, or drawn into a live viewer.

    Everything is drawn in the world frame w. With no ``viewer`` the scene
    lives in this process (:class:`InProcessWindow`) and :meth:`save_html`
    writes it; with a ``meshcat.Visualizer`` (one on a server of
    :func:`~statics.pictures.window.live_viewer`, or Pinocchio's
    ``MeshcatVisualizer.viewer``) every command goes to that viewer as it is
    drawn. Unless :meth:`set_camera` or :meth:`frame` is called, the saved
    page looks at everything drawn by the ``add_*`` methods
    (:attr:`drawn_points`; robots are framed only when alone).
    """

    def __init__(
        self,
        viewer: meshcat.Visualizer | None = None,
        background: Color = (1.0, 1.0, 1.0),
        show_grid: bool = False,
        show_axes: bool = False,
    ) -> None:
        self.window = InProcessWindow() if viewer is None else None
        self.viewer = meshcat.Visualizer(window=self.window) if viewer is None else viewer
        self._points: dict[str, list[np.ndarray]] = {}  # by node path, for the default camera
        self._robots: dict[str, _Robot] = {}
        self._meshes: dict[tuple[str | float | bool, ...], ShadedMeshGeometry] = {}
        self._camera_set = False
        self._legend = ""
        self._labels: dict[str, tuple[str, str]] = {}
        bg = as_rgb("background", background).tolist()
        self.viewer["/Background"].set_property("top_color", bg)
        self.viewer["/Background"].set_property("bottom_color", bg)
        self.viewer["/Grid"].set_property("visible", bool(show_grid))
        self.viewer["/Axes"].set_property("visible", bool(show_axes))

    def add_robot(
        self,
        model: pin.Model,
        visual_model: pin.GeometryModel,
        q: npt.ArrayLike,
        link_colors: Mapping[str, Color] | None = None,
        name: str = "robot",
        packed: bool = True,
    ) -> None:
        """Draw a robot's visual geometry at configuration ``q``.

        ``link_colors`` maps a link (body frame) name or a joint name to the
        colour of the meshes on that link, or moved directly by that joint (for
        example :func:`utilisation_color` of the joint's torque ratio); the
        others are :data:`NEUTRAL_COLOR`. ``name`` is the robot's node in the
        scene: meshes go to ``<name>/visuals/<geometry name>``, as Pinocchio's
        ``MeshcatVisualizer`` names them, so its ``display`` moves them too.
        Meshes are sent once per file as shaded binary triangles at full
        resolution (:func:`shaded_mesh`), ``packed`` into int16 positions
        (False: float32); primitive shapes are drawn by Pinocchio's
        ``MeshcatVisualizer``.
        """
        if not name or "/" in name:
            raise InvalidValueError("name", name, "a non-empty node name without '/'")
        q = as_array("q", q, (model.nq,))
        viz = MeshcatVisualizer(model, None, visual_model)
        viz.initViewer(viewer=self.viewer)
        # The names MeshcatVisualizer.loadViewerModel(rootNodeName=name) gives.
        viz.viewerRootNodeName, viz.viewerVisualGroupName = name, f"{name}/visuals"
        robot = _Robot(model, visual_model, viz)
        colors = robot.check_colors(link_colors)
        for g in visual_model.geometryObjects:
            color = robot.geometry_color(g, colors)
            mesh = self._mesh(g, packed)
            if mesh is None:
                viz.loadViewerGeometryObject(g, pin.GeometryType.VISUAL, [*color, 1.0])
            else:
                self.viewer[robot.node(g)].set_object(mesh, material(color, shininess=12.0))
            robot.colors[g.name] = color
        self._robots[name] = robot
        robot.display(self.viewer, q)

    def _mesh(self, g: pin.GeometryObject, packed: bool) -> ShadedMeshGeometry | None:
        """The shaded mesh of a geometry, made once per mesh file; None for a primitive."""
        key = (g.meshPath, *g.meshScale.tolist(), packed)
        if not g.meshPath or key not in self._meshes:
            triangles = _triangles(g.geometry)
            if triangles is None:
                return None
            vertices, faces = triangles
            vertices = vertices / g.meshScale  # coal's mesh is scaled; the transform scales it
            self._meshes[key] = shaded_mesh(vertices, faces, packed=packed)
        return self._meshes[key]

    def move_robot(
        self,
        q: npt.ArrayLike,
        link_colors: Mapping[str, Color] | None = None,
        name: str = "robot",
    ) -> None:
        """Move robot ``name`` to ``q`` and recolour its links; no mesh is sent again.

        Only transforms (as Pinocchio's ``display`` sets them) and, for links whose colour
        changes, a ``color`` property go to the viewer. ``link_colors`` as in
        :meth:`add_robot` (links not named turn neutral).
        """
        if name not in self._robots:
            raise UnknownNameError("robot", name, sorted(self._robots))
        robot = self._robots[name]
        q = as_array("q", q, (robot.model.nq,))
        colors = robot.check_colors(link_colors)
        for g in robot.visual_model.geometryObjects:
            color = robot.geometry_color(g, colors)
            if not np.array_equal(color, robot.colors[g.name]):
                self.viewer[robot.node(g)].set_property("color", [*color.tolist(), 1.0])
                robot.colors[g.name] = color
        robot.display(self.viewer, q)

    def robot_bounds(
        self, geometry_names: Sequence[str] | None = None, name: str = "robot"
    ) -> np.ndarray:
        """Corners (8 k, 3) [m] of the world bounding boxes of robot ``name``'s geometries.

        Only the geometries in ``geometry_names`` when given; meshes by
        their vertices' bounding box, primitives by their placement.
        """
        if name not in self._robots:
            raise UnknownNameError("robot", name, sorted(self._robots))
        robot = self._robots[name]
        corners = []
        unit = np.array(np.meshgrid([0, 1], [0, 1], [0, 1])).reshape(3, -1).T
        for g, wMg in zip(robot.visual_model.geometryObjects, robot.visual_data.oMg):
            if geometry_names is not None and g.name not in geometry_names:
                continue
            g.geometry.computeLocalAABB()
            box = g.geometry.aabb_local
            low, high = box.min_, box.max_  # coal's mesh is already scaled
            corners.append((low + unit * (high - low)) @ wMg.rotation.T + wMg.translation)
        if not corners:
            raise InvalidValueError(
                "geometry_names", geometry_names, "names of geometries of the robot"
            )
        return np.vstack(corners)

    def add_object(
        self,
        name: str,
        shape: str,
        wMo: pin.SE3 | npt.ArrayLike,
        size: npt.ArrayLike | None = None,
        mesh_path: str | os.PathLike | None = None,
        color: Color = (0.7, 0.7, 0.7),
        opacity: float = 0.35,
    ) -> None:
        """Draw an object at pose ``wMo``, translucent by default so cones inside it show.

        ``shape`` and ``size``: ``"sphere"`` (radius [m]), ``"box"`` (side
        lengths (3,) [m]), ``"cylinder"`` (radius, length) [m] with its axis
        along the object's z axis, ``"mesh"`` (``mesh_path`` to a .dae, .obj
        or .stl file in m; ``size`` unused; the default camera frames only its
        origin).
        """
        wMo = as_se3("wMo", wMo)
        H = wMo.homogeneous
        if shape in ("sphere", "box", "cylinder"):
            sizes = {"sphere": (), "box": (3,), "cylinder": (2,)}[shape]
            dims = as_array("size", np.nan if size is None else size, sizes)
            if np.any(dims <= 0.0):
                raise InvalidValueError("size", size, f"positive dimensions [m] for a {shape}")
        if shape == "sphere":
            geometry, extent = mg.Sphere(float(dims)), float(dims)
        elif shape == "box":
            geometry, extent = mg.Box(dims.tolist()), 0.5 * float(np.linalg.norm(dims))
        elif shape == "cylinder":
            radius, length = dims
            geometry = mg.Cylinder(float(length), float(radius))
            H = H @ _y_to(np.array([0.0, 0.0, 1.0]), np.zeros(3))
            extent = float(np.hypot(radius, 0.5 * length))
        elif shape == "mesh":
            if mesh_path is None or Path(mesh_path).suffix.lower() not in _MESH_LOADERS:
                raise InvalidValueError("mesh_path", mesh_path, "a .dae, .obj or .stl file")
            suffix = Path(mesh_path).suffix.lower()
            read_mesh_vertices(mesh_path)  # a regular file that parses, with sane vertices
            geometry, extent = _MESH_LOADERS[suffix](os.fspath(mesh_path)), 0.0
        else:
            raise InvalidValueError("shape", shape, "'sphere', 'box', 'cylinder' or 'mesh'")
        node = self._node("objects", name)
        node.set_object(geometry, material(color, opacity))
        node.set_transform(H)
        # Drawn before the other translucent items, so that it tints neither them
        # nor the arrows inside it more than its own opacity says.
        node["<object>"].set_property("renderOrder", -1)
        self._points[f"objects/{name}"] = [
            wMo.translation + extent * e for e in np.vstack([np.eye(3), -np.eye(3)])
        ]

    def add_polytope(
        self,
        name: str,
        vertices_w: npt.ArrayLike,
        triangles: npt.ArrayLike,
        color: Color = (0.1, 0.65, 0.45),
        opacity: float = 0.3,
        crease_deg: float = CREASE_DEG,
        max_edges: int = MAX_EDGE_LINES,
    ) -> None:
        """Draw a convex polytope, its hull's ``triangles`` (t, 3) indices into
        ``vertices_w`` (n, 3) [m]: a translucent surface shaded flat, each facet in one
        tone, and the edges where facets meet at more than ``crease_deg`` as lines of the
        colour darkened, unless there are more than ``max_edges`` of them. No triangle
        draws nothing.
        """
        V = as_array("vertices_w", vertices_w, (None, 3))
        T = np.asarray(triangles)
        if T.ndim != 2 or T.shape[1:] != (3,) or not np.issubdtype(T.dtype, np.integer):
            raise InvalidValueError("triangles", T.shape, "(t, 3) integer indices")
        if T.size and (T.min() < 0 or T.max() >= len(V)):
            raise InvalidValueError(
                "triangles", (int(T.min()), int(T.max())), "indices of vertices_w"
            )
        node = self._node("polytopes", name)
        node.delete()
        self._points.pop(f"polytopes/{name}", None)
        if not len(T):
            return
        T = _outward(V, T)
        rgb = as_rgb("color", color)
        surface = material(rgb, opacity, emissive=hex_code(0.15 * rgb))
        node["faces"].set_object(shaded_mesh(V, T, crease_deg=0.1, packed=False), surface)
        node["faces"]["<object>"].set_property("renderOrder", -1)  # under the cones and arrows
        edges = _crease_edges(V, T, crease_deg)
        if 0 < len(edges) <= max_edges:
            lines = mg.PointsGeometry(V[edges].reshape(-1, 3).T.astype(np.float32))
            node["edges"].set_object(
                mg.LineSegments(lines, mg.LineBasicMaterial(color=hex_code(0.5 * rgb), opacity=0.4))
            )
        self._points[f"polytopes/{name}"] = list(V[np.unique(T)])

    def add_contact_frame(self, name: str, wMc: pin.SE3 | npt.ArrayLike, length: float) -> None:
        """Draw contact frame c as x, y, z arrows (red, green, blue) of ``length`` [m]."""
        wMc = as_se3("wMc", wMc)
        length = _positive("length", length)
        node = self._node("frames", name)
        for axis, unit in zip("xyz", np.eye(3)):
            direction = wMc.rotation @ unit
            self._arrow(node[axis], wMc.translation, length * direction, length / 30, unit)
        self._points[f"frames/{name}"] = [wMc.translation]

    def add_friction_cone(
        self,
        name: str,
        wMc: pin.SE3 | npt.ArrayLike,
        mu: float,
        height: float,
        polyhedral_edges: int | None = None,
        gamma: float | None = None,
        color: Color = (0.1, 0.45, 1.0),
        opacity: float = 0.35,
    ) -> None:
        """Draw the friction cone ``||f_t|| <= mu f_z`` of contact frame c.

        Apex at the contact point, axis along the contact z axis (into the
        object), ``height`` [m] along it: a translucent surface. With
        ``polyhedral_edges`` n, also its inner polyhedral approximation as a
        wire pyramid whose edges lie on the cone at angles ``2 pi j / n`` from
        the x axis. With ``gamma`` [m] (soft finger, ``|m_z| <= gamma f_z``),
        also a disc of radius ``gamma`` around the contact point in the
        tangent plane: the lever arm of the torsional friction.
        """
        wMc = as_se3("wMc", wMc)
        mu = float(as_array("mu", mu, ()))
        if mu < 0.0:
            raise InvalidValueError("mu", mu, "a friction coefficient >= 0")
        height = _positive("height", height)
        rgb = as_rgb("color", color)
        node = self._node("cones", name)
        node.delete()
        node.set_transform(wMc.homogeneous)
        # Half self-lit, so that the cone keeps its hue on its shadowed side.
        surface = material(rgb, opacity, emissive=hex_code(0.5 * rgb))
        node["exact"].set_object(_cone_mesh(mu * height, height, _CONE_SIDES), surface)
        if polyhedral_edges is not None:
            n = int(polyhedral_edges)
            if n != polyhedral_edges or n < 3:
                raise InvalidValueError("polyhedral_edges", polyhedral_edges, "an integer >= 3")
            node["polyhedral"].set_object(
                _cone_mesh(mu * height, height, n),
                material(0.6 * rgb, wireframe=True),
            )
        if gamma is not None:
            disc = mg.Cylinder(height / 100, _positive("gamma", gamma))
            node["torsion"].set_object(disc, material(rgb, min(1.0, 2 * opacity)))
            node["torsion"].set_transform(_y_to(np.array([0.0, 0.0, 1.0]), np.zeros(3)))
        self._points[f"cones/{name}"] = [wMc.translation, wMc.act(np.array([0.0, 0.0, height]))]

    def add_force_arrow(
        self,
        name: str,
        origin_w: npt.ArrayLike,
        force_w: npt.ArrayLike,
        scale_m_per_N: float,
        color: Color = (0.9, 0.0, 0.6),
        radius: float = 0.002,
        on_top: bool = False,
    ) -> None:
        """Draw force ``force_w`` [N] as a shaft and a cone head, ``scale_m_per_N`` m long per N.

        The arrow starts at ``origin_w`` [m] and points along the force: a
        contact force applied ON the object starts at the contact point and
        points into the object, inside its friction cone when it obeys it.
        ``radius`` [m] is the shaft radius. ``on_top`` draws it over every
        other mesh (seen through the fingers that hide it). A zero force
        draws nothing.
        """
        origin = as_array("origin_w", origin_w, (3,))
        vector = _positive("scale_m_per_N", scale_m_per_N) * as_array("force_w", force_w, (3,))
        node = self._node("forces", name)
        rgb = as_rgb("color", color)
        self._arrow(node, origin, vector, _positive("radius", radius), rgb, on_top=on_top)
        self._points[f"forces/{name}"] = [origin, origin + vector]

    def add_torque_arrow(
        self,
        name: str,
        origin_w: npt.ArrayLike,
        torque_w: npt.ArrayLike,
        scale_m_per_Nm: float,
        color: Color = (0.55, 0.1, 0.9),
        radius: float = 0.002,
    ) -> None:
        """Draw moment ``torque_w`` [N m] from ``origin_w`` [m] as a double-headed arrow.

        The arrow is ``scale_m_per_Nm`` m long per N m, along the moment axis
        (right-hand rule). A zero moment draws nothing.
        """
        origin = as_array("origin_w", origin_w, (3,))
        vector = _positive("scale_m_per_Nm", scale_m_per_Nm) * as_array("torque_w", torque_w, (3,))
        node = self._node("torques", name)
        rgb = as_rgb("color", color)
        self._arrow(node, origin, vector, _positive("radius", radius), rgb, heads=2)
        self._points[f"torques/{name}"] = [origin, origin + vector]

    def add_dashed_line(
        self, name: str, start_w: npt.ArrayLike, end_w: npt.ArrayLike, radius: float, color: Color
    ) -> None:
        """Draw a dashed line of :data:`DASHES` cylinders of ``radius`` [m] from ``start_w``
        to ``end_w`` [m], over every other mesh (e.g. two contacts that a passive internal
        force joins)."""
        start, end = as_array("start_w", start_w, (3,)), as_array("end_w", end_w, (3,))
        node = self._node("lines", name)
        node.delete()
        vector = end - start
        length = float(np.linalg.norm(vector))
        if length == 0.0:
            return
        direction, period = vector / length, length / DASHES
        surface = material(color, depthTest=False, transparent=True)
        for k in range(DASHES):
            centre = start + (k + 0.5) * period * direction
            node[f"dash{k}"].set_object(mg.Cylinder(DASH_FILL * period, radius), surface)
            node[f"dash{k}"].set_transform(_y_to(direction, centre))
            node[f"dash{k}"]["<object>"].set_property("renderOrder", 10)
        self._points[f"lines/{name}"] = [start, end]

    def add_marker(self, name: str, point_w: npt.ArrayLike, radius: float, color: Color) -> None:
        """Draw a small ball of ``radius`` [m] at ``point_w`` [m], over every other mesh."""
        point = as_array("point_w", point_w, (3,))
        node = self._node("markers", name)
        node.set_object(
            mg.Sphere(_positive("radius", radius)),
            material(color, depthTest=False, transparent=True),
        )
        node.set_transform(pin.SE3(np.eye(3), point).homogeneous)
        node["<object>"].set_property("renderOrder", 10)
        self._points[f"markers/{name}"] = [point]

    def _arrow(
        self,
        node: meshcat.Visualizer,
        start: np.ndarray,
        vector: np.ndarray,
        radius: float,
        color: np.ndarray,
        heads: int = 1,
        on_top: bool = False,
    ) -> None:
        """Shaft cylinder plus ``heads`` cone heads in a row ending at ``start + vector``."""
        node.delete()
        length = float(np.linalg.norm(vector))
        if length == 0.0:
            return
        direction = vector / length
        head = min(0.35 * length / heads, 6.0 * radius)
        shaft = length - heads * head
        # On top: in three.js's transparent pass (after the translucent cones), unhidden.
        on_top_kwargs = {"depthTest": False, "transparent": True} if on_top else {}
        surface = material(color, **on_top_kwargs)
        parts = []
        if shaft > 0.0:
            node["shaft"].set_object(mg.Cylinder(shaft, radius), surface)
            node["shaft"].set_transform(_y_to(direction, start + 0.5 * shaft * direction))
            parts.append("shaft")
        for k in range(heads):
            cone = mg.Cylinder(head, radiusTop=0.0, radiusBottom=2.0 * radius)
            centre = start + (shaft + (k + 0.5) * head) * direction
            node[f"head{k}"].set_object(cone, surface)
            node[f"head{k}"].set_transform(_y_to(direction, centre))
            parts.append(f"head{k}")
        if on_top:  # drawn last, so that nothing drawn after paints over it
            for part in parts:
                node[part]["<object>"].set_property("renderOrder", 10)

    def add_label(self, name: str, point_w: npt.ArrayLike, text: str, kind: str = "") -> None:
        """Label ``point_w`` [m] with ``text`` (static page only: meshcat 0.3.2 draws no text).

        The label is an HTML box next to the point, moved with the view: the
        point is the scene node ``labels/<name>``, projected by the page's
        camera every frame. ``kind`` is an extra CSS class (``"warning"``,
        ``"unloaded"``) that changes the box's border colour.
        """
        point = as_array("point_w", point_w, (3,))
        self._node("labels", name).set_transform(pin.SE3(np.eye(3), point).homogeneous)
        self._labels[name] = (text, kind)
        self._points[f"labels/{name}"] = [point]

    def set_legend(
        self, entries: Sequence[tuple[str, Color | str]], title: str = "", notes: Sequence[str] = ()
    ) -> None:
        """Show a legend in the page's top-left corner (static page only).

        Each entry is a label and a swatch: an RGB colour, or a CSS
        background (e.g. a ``linear-gradient``). ``notes`` are lines of text
        below the swatches. meshcat 0.3.2 has no overlay API, so the legend is
        a plain HTML block added to the saved page: it stays fixed and
        legible whatever the view.
        """
        self._legend = legend_html(entries, title, notes)

    def set_camera(self, position: npt.ArrayLike, target: npt.ArrayLike) -> None:
        """Place the camera at ``position`` [m] looking at ``target`` [m] (world frame)."""
        position = as_array("position", position, (3,))
        target = as_array("target", target, (3,))
        if np.allclose(position, target):
            raise InvalidValueError("position", tuple(position), "a point other than target")
        # meshcat's orbit controls always look at the three.js origin: shift the
        # scene root so that the target sits there.
        H = np.eye(4)
        H[:3, 3] = -target
        self.viewer.set_transform(H)
        # The camera sits in meshcat's y-up frame "rotated": (x, y, z) -> (x, z, -y).
        offset = position - target
        camera = self.viewer["/Cameras/default/rotated/<object>"]
        camera.set_property("position", [offset[0], offset[2], -offset[1]])
        camera.set_property("fov", CAMERA_FOV_DEG)
        self._camera_set = True

    def frame(
        self,
        points_w: npt.ArrayLike,
        view_direction: npt.ArrayLike = (1.0, 0.35, 0.25),
        margin: float = 1.15,
        aspect: float = 4.0 / 3.0,
    ) -> None:
        """Point the camera at ``points_w`` (N, 3) [m] from ``view_direction`` so all of them show.

        ``view_direction`` goes from the points towards the camera (the
        default: from the front, +x, a little to the left and above). The
        camera looks at the centre of the points' bounding box, from the
        nearest distance at which every point projects inside a view of
        vertical angle :data:`CAMERA_FOV_DEG` and width/height ``aspect``,
        times ``margin`` (>= 1 keeps them off the border); the points are
        taken as at least 5 cm apart from the centre.
        """
        points = as_array("points_w", points_w, (None, 3))
        direction = as_array("view_direction", view_direction, (3,))
        if points.shape[0] == 0:
            raise InvalidValueError("points_w", points.shape, "at least one point")
        if np.linalg.norm(direction) == 0.0:
            raise InvalidValueError("view_direction", tuple(direction), "a nonzero vector")
        back = direction / np.linalg.norm(direction)
        # Camera axes: right and up span the image plane (meshcat's up is world z).
        right = np.cross(np.array([0.0, 0.0, 1.0]), back)
        right = right / np.linalg.norm(right) if np.linalg.norm(right) > 1e-9 else np.eye(3)[0]
        up = np.cross(back, right)
        centre = 0.5 * (points.min(axis=0) + points.max(axis=0))
        local = points - centre
        tan_v = np.tan(np.radians(CAMERA_FOV_DEG / 2))
        tan_h = _positive("aspect", aspect) * tan_v
        # A point at depth d - p.back is inside when |p.right| <= tan_h (d - p.back), etc.
        distance = max(
            0.05 / tan_v,
            float(np.max(local @ back + np.abs(local @ right) / tan_h)),
            float(np.max(local @ back + np.abs(local @ up) / tan_v)),
        )
        distance = _positive("margin", margin) * distance
        self.set_camera(centre + distance * back, centre)

    def to_html(self) -> str:
        """The self-contained page: three.js and all meshes inlined, no network needed.

        meshcat's "Open Controls" bar is hidden; the legend and labels are
        overlaid on the picture.
        """
        if not self._camera_set:
            points = self.drawn_points if self._points else self._robot_placements()
            if len(points):
                self.frame(points)
                self._camera_set = False  # keep framing what is drawn until told otherwise
        return with_overlays(self.viewer.static_html(), self._legend, self._labels)

    @property
    def drawn_points(self) -> np.ndarray:
        """Points (n, 3) [m] of what the ``add_*`` methods drew, robots excepted (read-only).

        What the default camera frames: an object's bounding sphere (its
        poles on the frame axes), a contact frame's origin, a cone's apex and
        the centre of its base, an arrow's tail and tip, a marker's or a
        label's point. An item drawn again under the same name replaces its
        points; :meth:`clear` forgets the points of a group.
        """
        points = np.array([p for item in self._points.values() for p in item], dtype=float)
        points = points.reshape(-1, 3)
        freeze(points)
        return points

    def clear(self, *groups: str) -> None:
        """Delete everything drawn in ``groups`` (names of :data:`GROUPS`), labels included.

        The deleted items leave :attr:`drawn_points` (and the default camera);
        robots, the legend and the camera stay.

        Raises:
            UnknownNameError: a group not in :data:`GROUPS` (checked before anything is deleted).
        """
        for group in groups:
            if group not in GROUPS:
                raise UnknownNameError("scene group", group, GROUPS)
        for group in groups:
            self.viewer[group].delete()
            self._points = {
                path: points
                for path, points in self._points.items()
                if not path.startswith(f"{group}/")
            }
        if "labels" in groups:
            self._labels.clear()

    def _robot_placements(self) -> list[np.ndarray]:
        """Origins [m] of the robots' visual geometries, as last displayed."""
        return [M.translation for r in self._robots.values() for M in r.visual_data.oMg]

    def save_html(self, path: str | os.PathLike) -> Path:
        """Write :meth:`to_html` to ``path`` (atomically) and return it as an absolute path.

        Raises:
            PathError: the folder is missing or not writable, or ``path`` is a
                directory or a device (checked before the page is built).
        """
        path = output_path("path", path).resolve()
        return write_atomic("path", path, self.to_html())

    def show(self) -> str:
        """Print and return where to look at the scene.

        A live viewer's URL (open it in a browser; in Jupyter,
        ``scene.viewer.jupyter_cell()`` embeds it); for an in-process scene,
        the ``file://`` URL of the page saved to a temporary file.
        """
        if self.window is None:
            url = self.viewer.url()
        else:
            handle, name = tempfile.mkstemp(prefix="statics-scene-", suffix=".html")
            os.close(handle)
            url = self.save_html(name).as_uri()
        print(url)
        return url

    def _node(self, group: str, name: str) -> meshcat.Visualizer:
        if not name or name.startswith("/"):
            raise InvalidValueError("name", name, "a non-empty relative meshcat path")
        return self.viewer[f"{group}/{name}"]
