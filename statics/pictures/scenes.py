"""Ready-made pictures: a torque budget on its robot, or a grasp on its own.

Conventions of both pictures (they are stated in the page's legend too):

- each contact's exact friction cone, apex at the contact, opening into the
  object; its height is the normal force times the force scale, so the
  force arrow ends on the cone's base disc, inside it exactly when the force
  obeys friction; the wire pyramid inside it is the polyhedral cone the
  solver used;
- contact forces applied ON the object as arrows from the contact point,
  drawn over the fingers, coloured by friction use (:func:`utilisation_color`:
  grey below 30 %, amber, red at the cone's boundary), in mm per N; a contact
  that carries no force is a grey ball with a dashed label;
- a label at each contact: finger, normal force, friction use;
- the external wrench on the object (gravity and task load) as a magenta force
  arrow and, if any, a purple double-headed torque arrow at the object origin;
- robot links coloured by the utilisation of the joint that moves them, on
  the same scale; contacts on links other than fingertips (not in the
  budget) as orange balls with a warning label.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import meshcat
import numpy as np
import numpy.typing as npt
import pinocchio as pin

from statics.analysis.forces import ContactForces
from statics.choices import Choice
from statics.geometry import DetectedContact, RigidObject, ShapeKind
from statics.manipulator.budget import TorqueBudget
from statics.pictures.colors import NEUTRAL_BELOW, NEUTRAL_COLOR, utilisation_color
from statics.pictures.scene import Scene

#: The dashed lines between contacts joined by a passive internal force.
PASSIVE_COLOR = (0.1, 0.45, 0.95)
EXTERNAL_FORCE_COLOR = (0.9, 0.0, 0.6)  # magenta: off the grey-amber-red scale
EXTERNAL_TORQUE_COLOR = (0.55, 0.1, 0.9)
CONE_COLOR = (0.1, 0.45, 1.0)
WARNING_COLOR = (1.0, 0.47, 0.0)  # orange: a contact the budget leaves out
ARROW_NEUTRAL = (0.15, 0.2, 0.3)  # dark slate: arrows at low friction use stand out
#: A contact whose normal force is below this [N] is drawn as unloaded.
UNLOADED_BELOW_N = 1e-6


def _gradient(neutral: tuple[float, float, float]) -> str:
    """CSS gradient of :func:`utilisation_color` from 0 to 100 %."""
    stops = []
    for u in (0.0, NEUTRAL_BELOW, 0.65, 1.0):
        rgb = ", ".join(str(round(255 * c)) for c in utilisation_color(u, neutral))
        stops.append(f"rgb({rgb}) {100 * u:.0f}%")
    return f"linear-gradient(to right, {', '.join(stops)})"


class VisualRobot(Protocol):
    """What :func:`budget_scene` needs of a robot (``robots.Assembly`` is one)."""

    @property
    def model(self) -> pin.Model: ...
    @property
    def visual_model(self) -> pin.GeometryModel: ...


class Camera(Choice):
    """What the budget picture frames."""

    HAND = "hand"  # the hand and the object; the arm leaves the frame
    OBJECT = "object"  # the object, its contacts, cones and arrows
    ROBOT = "robot"  # the whole robot and the object


def _force_scale(forces_w: np.ndarray, length: float) -> float:
    """m per N so that the largest force arrow is ``length`` [m] long."""
    largest = float(np.max(np.linalg.norm(forces_w, axis=1), initial=0.0))
    return length / largest if largest > 0.0 else 1.0


def _object_extent(shape: str, size: float | np.ndarray) -> float:
    if shape == "sphere":
        return float(np.max(size))
    dims = np.atleast_1d(size)
    if shape == "box":
        return 0.5 * float(np.max(dims))
    return max(float(dims[0]), 0.5 * float(dims[1]))  # cylinder (radius, length)


class _GraspDrawing:
    """Draws object, contacts, cones, arrows and labels of contact forces into a scene."""

    def __init__(self, scene: Scene, shape: str, size: float | np.ndarray) -> None:
        self.scene, self.shape, self.size = scene, shape, size
        self.extent = _object_extent(shape, size)

    def draw(
        self,
        wMo: pin.SE3,
        forces: ContactForces,
        w_ext: np.ndarray,
        utilisation: Sequence[float] | None = None,
    ) -> float:
        """Everything of one set of forces, replacing what was drawn; returns m per N.

        ``utilisation``: the friction use printed per contact (default the forces' own,
        against the cones drawn; a budget passes its use against the true mu).
        """
        self.scene.clear("frames", "cones", "forces", "torques", "markers", "labels")
        self.scene.add_object("object", self.shape, wMo, size=self.size)
        grasp = forces.grasp
        forces_w = np.array(
            [
                (wMo * c.oMc).rotation @ (c.basis @ f)[:3]
                for c, f in zip(grasp.contacts, forces.contact_forces)
            ]
        )
        scale = _force_scale(np.vstack([forces_w, w_ext[None, :3]]), 1.5 * self.extent)
        uses = forces.friction_utilisation if utilisation is None else utilisation
        self._contacts(wMo, forces, uses, scale, 0.4 * self.extent)
        self._external(wMo, w_ext, scale)
        return scale

    def _contacts(
        self,
        wMo: pin.SE3,
        forces: ContactForces,
        uses: Sequence[float] | np.ndarray,
        scale: float,
        min_height: float,
    ) -> None:
        scene = self.scene
        for i, (c, f, u) in enumerate(zip(forces.grasp.contacts, forces.contact_forces, uses)):
            name = c.name or f"contact{i}"
            wMc = wMo * c.oMc
            F_c = c.basis @ f
            f_n = float(F_c[2])
            unloaded = f_n < UNLOADED_BELOW_N
            scene.add_contact_frame(name, wMc, 0.6 * min_height)
            outside = wMc.act(np.array([0.0, 0.0, -0.5 * min_height]))  # off the fingertip
            if not c.model.has_cone:  # a rigid attachment: any wrench, no cone to draw
                force_w, torque = wMc.rotation @ F_c[:3], F_c[3:]
                scene.add_force_arrow(
                    name, wMc.translation, force_w, scale, ARROW_NEUTRAL, on_top=True
                )
                text = f"{name}: {np.linalg.norm(F_c[:3]):.2f} N, {np.linalg.norm(torque):.2f} N m"
                scene.add_label(name, outside, f"{text} (bolted)")
                continue
            if c.model.value != "frictionless":
                scene.add_friction_cone(
                    name,
                    wMc,
                    c.mu,
                    max(f_n * scale, min_height),
                    polyhedral_edges=forces.edges,
                    gamma=c.gamma if c.model.has_torsion else None,
                    color=NEUTRAL_COLOR if unloaded else CONE_COLOR,
                    opacity=0.25 if unloaded else 0.35,
                )
            if unloaded:
                scene.add_marker(name, wMc.translation, 0.12 * min_height, NEUTRAL_COLOR)
                scene.add_label(name, outside, f"{name}: unloaded, 0 N", "unloaded")
                continue
            force_w = wMc.rotation @ F_c[:3]
            color = utilisation_color(min(u, 1.0), ARROW_NEUTRAL)
            scene.add_force_arrow(name, wMc.translation, force_w, scale, color, on_top=True)
            scene.add_label(name, outside, f"{name}: {f_n:.2f} N, friction {100 * u:.0f} %")

    def _external(self, wMo: pin.SE3, w_ext: np.ndarray, scale: float) -> None:
        force_w, torque_w = wMo.rotation @ w_ext[:3], wMo.rotation @ w_ext[3:]
        self.scene.add_force_arrow(
            "external", wMo.translation, force_w, scale, EXTERNAL_FORCE_COLOR, on_top=True
        )
        if np.linalg.norm(torque_w) > 0.0:
            self.scene.add_torque_arrow(
                "external", wMo.translation, torque_w, scale * 10.0, EXTERNAL_TORQUE_COLOR
            )


def _any_unloaded(forces: ContactForces) -> bool:
    f_n = [(c.basis @ f)[2] for c, f in zip(forces.grasp.contacts, forces.contact_forces)]
    return bool(min(f_n) < UNLOADED_BELOW_N)


def _legend(
    edges: int,
    mu: float,
    scale: float,
    links: bool,
    unloaded: bool,
    warnings: bool,
    safety_factor: float = 1.0,
    cones: bool = True,
) -> list[tuple[str, tuple[float, float, float] | str]]:
    """The legend's entries; without ``cones`` (a rigid attachment) no cone or friction."""
    scale_text = f"grey below {100 * NEUTRAL_BELOW:.0f} %, amber 65 %, red 100 %"
    entries: list[tuple[str, tuple[float, float, float] | str]] = []
    if links:
        entries.append((f"link: joint torque / limit, {scale_text}", _gradient(NEUTRAL_COLOR)))
    if not cones:
        attachment = f"arrow: the attachment's force on the object, {1e3 * scale:.1f} mm per N"
        same = ("gravity and task load on the object, same scale", EXTERNAL_FORCE_COLOR)
        return [*entries, (attachment, ARROW_NEUTRAL), same]
    entries += [
        (f"arrow: contact friction use, {scale_text}", _gradient(ARROW_NEUTRAL)),
        (
            f"exact friction cone, mu = {mu:g}; height = normal force x scale"
            if safety_factor == 1.0
            else f"friction cone of mu / S = {mu:g} (S = {safety_factor:g}, true mu "
            f"{mu * safety_factor:g}); height = normal force x scale",
            CONE_COLOR,
        ),
        (
            f"{edges}-edge inner pyramid (the cone the solver used)",
            tuple(0.6 * np.array(CONE_COLOR)),
        ),
        (f"arrows: forces on the object, {1e3 * scale:.1f} mm per N", utilisation_color(1.0)),
        ("gravity and task load on the object, same scale", EXTERNAL_FORCE_COLOR),
    ]
    if unloaded:
        entries.append(("contact carrying no force", NEUTRAL_COLOR))
    if warnings:
        entries.append(
            ("object touches a link, not a fingertip (not in the budget)", WARNING_COLOR)
        )
    return entries


def _object_shape(
    held: object, obj: RigidObject | None, default_radius: float = 0.02
) -> tuple[str, float | np.ndarray]:
    """The shape to draw: from ``obj``, else from a held object's ``shape`` if it has one.

    Capsules and convex hulls are drawn as their bounding sphere.
    """
    if obj is not None:
        if obj.kind is ShapeKind.SPHERE:
            return "sphere", float(obj.size[0])
        if obj.kind is ShapeKind.BOX:
            return "box", np.asarray(obj.size)
        if obj.kind is ShapeKind.CYLINDER:
            return "cylinder", np.asarray(obj.size)
        return "sphere", _bounding_radius(obj)
    shape = getattr(held, "shape", None)
    box_size = getattr(shape, "size", None)
    if box_size is not None:
        return "box", np.asarray(box_size, dtype=float)
    return "sphere", float(getattr(shape, "radius", default_radius))


def _bounding_radius(obj: RigidObject) -> float:
    """Radius [m] of a sphere about the shape frame's origin holding the shape (coal's AABB)."""
    obj.geometry.computeLocalAABB()
    return float(obj.geometry.aabb_radius + np.linalg.norm(obj.geometry.aabb_center))


def hand_geometries(model: pin.Model, visual_model: pin.GeometryModel, frames: Sequence[str]):
    """Names of the visual geometries of the hand that carries the contact ``frames``.

    The hand is the last joint that every contact's chain to the root shares,
    and every joint after it; for a hand alone, the whole robot.
    """
    chains = [list(model.supports[model.frames[model.getFrameId(f)].parentJoint]) for f in frames]
    common = 0
    for joints in zip(*chains):
        if len(set(joints)) > 1:
            break
        common = joints[0]
    hand = {j for chain in chains for j in chain[chain.index(common) :]}
    return [g.name for g in visual_model.geometryObjects if g.parentJoint in hand]


class BudgetScene(Scene):
    """Picture of a torque budget: the robot at its q, the object, cones, forces and labels.

    Made by :func:`budget_scene`; :meth:`update` shows another budget of the
    same robot and object (a new q, new forces) without sending the meshes again.
    """

    def __init__(
        self,
        robot: VisualRobot,
        budget: TorqueBudget,
        obj: RigidObject | None = None,
        camera: Camera | str = Camera.HAND,
        view_direction: Sequence[float] = (1.0, -1.0, 0.5),
        viewer: meshcat.Visualizer | None = None,
        full_meshes: bool = False,
        link_contacts: Sequence[DetectedContact] = (),
    ) -> None:
        super().__init__(viewer)
        camera = Camera.parse(camera)
        self.robot = robot
        model, visual = robot.model, robot.visual_model
        self.hand = hand_geometries(model, visual, [c.frame for c in budget.contacts])
        self.add_robot(model, visual, budget.q, self._link_colors(budget), packed=not full_meshes)
        self._drawing = _GraspDrawing(self, *_object_shape(budget.held, obj))
        self.update(budget, link_contacts)
        grasp_points = self.drawn_points
        if camera is Camera.HAND:
            points = np.vstack([grasp_points, self.robot_bounds(self.hand)])
        elif camera is Camera.ROBOT:
            points = np.vstack([grasp_points, self.robot_bounds()])
        else:
            points = grasp_points
        self.frame(points, view_direction=view_direction)

    def _link_colors(self, budget: TorqueBudget) -> dict[str, tuple[float, float, float]]:
        names = set(self.robot.model.names)
        return {
            n: utilisation_color(u)
            for n, u in zip(budget.joint_names, budget.utilisation)
            if n in names
        }

    def _passive_pairs(self, budget: TorqueBudget) -> None:
        """A dashed line between each pair of contacts that a passive internal force joins
        (a hyperstatic grasp: :attr:`TorqueBudget.passive_internal`)."""
        self.clear("lines")
        points = [c.wMc.translation for c in budget.contacts]
        for i, j in budget.passive_internal.pairs():
            name = f"passive/{budget.contacts[i].name}-{budget.contacts[j].name}"
            self.add_dashed_line(
                name, points[i], points[j], 0.02 * self._drawing.extent, PASSIVE_COLOR
            )

    def update(self, budget: TorqueBudget, link_contacts: Sequence[DetectedContact] = ()) -> None:
        """Show ``budget`` (same robot and object): moves and recolours the robot, redraws the rest.

        ``link_contacts``: contacts on links other than fingertips (a
        ``ContactDetection``'s ``link_contacts``), drawn as warnings.
        """
        self.move_robot(budget.q, self._link_colors(budget))
        uses = [c.friction_utilisation for c in budget.contacts]  # against the true mu
        scale = self._drawing.draw(budget.held.wMo, budget.forces, budget.w_ext, uses)
        self._passive_pairs(budget)
        for c in link_contacts:
            self.add_marker(f"link/{c.link}", c.p_world, 0.05 * self._drawing.extent, WARNING_COLOR)
            outside = c.p_world - 0.2 * self._drawing.extent * c.n_world
            self.add_label(
                f"link/{c.link}", outside, f"{c.link}: touches, not in budget", "warning"
            )
        self.set_legend(*self.legend(budget, scale, bool(link_contacts)))

    def legend(
        self, budget: TorqueBudget, scale: float, warnings: bool
    ) -> tuple[list[tuple[str, tuple[float, float, float] | str]], str, list[str]]:
        """The legend's entries, title and notes of ``budget`` drawn at ``scale`` m per N
        (``warnings``: contacts on other links are drawn)."""
        title = (
            f"{budget.status.name}: most loaded joint {budget.most_loaded_joint} at "
            f"{100 * np.max(budget.utilisation):.0f} % of its limit"
        )
        contact = budget.forces.grasp.contacts[0]
        cones = contact.model.has_cone
        entries = _legend(
            budget.forces.edges,
            contact.mu,
            scale,
            links=True,
            unloaded=cones and _any_unloaded(budget.forces),
            warnings=warnings,
            safety_factor=budget.options.safety_factor,
            cones=cones,
        )
        note = "labels: normal force, friction use" if cones else "label: force and torque"
        return entries, title, [f"Arrows show through the fingers; {note}."]


def budget_scene(
    robot: VisualRobot,
    budget: TorqueBudget,
    obj: RigidObject | None = None,
    camera: Camera | str = Camera.HAND,
    view_direction: Sequence[float] = (1.0, -1.0, 0.5),
    viewer: meshcat.Visualizer | None = None,
    full_meshes: bool = False,
    link_contacts: Sequence[DetectedContact] = (),
) -> BudgetScene:
    """Picture of a torque budget: the robot at its q, the object, cones, forces and labels.

    Args:
        robot: the assembly the budget was computed for (``model``, ``visual_model``).
        budget: the result of :func:`statics.torque_budget`.
        obj: the object held, if it is a :class:`statics.RigidObject`; else it is
            drawn from the held object's ``shape`` (a sphere's ``radius`` or a
            box's ``size``) when it has one, else as a 2 cm sphere.
        camera: ``"hand"`` (the hand and the object, the arm leaving the
            frame), ``"object"`` (the object and its contacts) or ``"robot"``
            (all of it); see :class:`Camera`.
        view_direction: from the framed points towards the camera (world frame).
        viewer: a ``meshcat.Visualizer`` to draw into (a live server, Jupyter);
            None draws in this process, for :meth:`Scene.save_html`.
        full_meshes: send mesh vertices as float32; by default they are
            packed as int16 (steps of 1/65535 of each link's size), a file
            half the size with no visible change.
        link_contacts: contacts on non-fingertip links, drawn as warnings.
    """
    return BudgetScene(
        robot, budget, obj, camera, view_direction, viewer, full_meshes, link_contacts
    )


def grasp_scene(
    forces: ContactForces,
    shape: str = "box",
    size: float | npt.ArrayLike = (2.0, 2.0, 2.0),
    viewer: meshcat.Visualizer | None = None,
) -> Scene:
    """Picture of a grasp without a robot, in the object frame.

    Args:
        forces: contact forces on the grasp (:func:`statics.contact_forces`);
            their ``w_ext`` is drawn at the object origin.
        shape, size: the object, ``"box"`` (sides [m]) or ``"sphere"`` (radius [m]).
        viewer: as in :func:`budget_scene`.
    """
    scene = Scene(viewer)
    dims = np.asarray(size, dtype=float) if shape == "box" else float(np.max(size))
    scale = _GraspDrawing(scene, shape, dims).draw(pin.SE3.Identity(), forces, forces.w_ext)
    title = f"{forces.status.name} contact forces ({forces.objective.value})"
    contact = forces.grasp.contacts[0]
    legend = _legend(forces.edges, contact.mu, scale, False, _any_unloaded(forces), False)
    scene.set_legend(legend, title=title)
    return scene
