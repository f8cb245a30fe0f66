"""Picture of a wrench capacity: the budget's picture with the force polytope at the object.

The force polytope is the slice ``{F : (F, 0) in W}`` of the wrench capacity W
(:mod:`statics.manipulator.wrench_capacity`; Murray, Li and Sastry 1994, ch. 5): every
extra force on the object (world axes, at its centre, no extra torque) that the robot
resists on top of the object's weight and the task load. It is drawn as a translucent
hull centred on the object, ``s`` metres per newton with ``s`` chosen so that its
farthest vertex is :data:`POLYTOPE_LENGTH` from the centre (the legend states ``s``),
with labels at the six axis extremes (``+Fx 12.3 N``: the largest extra force along
that axis, on the hull) and the force margin (the radius of the largest ball about the
centre inside the hull) as an arrow along the weakest direction, labelled in N.
"""

from __future__ import annotations

from collections.abc import Sequence

import meshcat
import numpy as np

from statics.exceptions import InvalidValueError
from statics.geometry import DetectedContact, RigidObject
from statics.manipulator.budget import CapacityStatus, TorqueBudget
from statics.manipulator.wrench_capacity import AXES, AXIS_LABELS, Polytope, WrenchCapacity
from statics.pictures.scenes import BudgetScene, Camera, VisualRobot

#: The length [m] at which the force polytope's farthest vertex is drawn.
POLYTOPE_LENGTH = 0.15
POLYTOPE_COLOR = (0.1, 0.65, 0.45)  # green: off the grey-amber-red scale and the cones' blue
WEAKEST_COLOR = (0.0, 0.35, 0.25)  # dark green: the force margin's arrow
#: The polytope's scene name (its labels are ``labels/capacity/+Fx``... and
#: ``labels/capacity/weakest``).
POLYTOPE_NAME = "force_polytope"
#: An axis extreme drawn closer than this [m] to the force margin's tip is labelled
#: with it, in one label (two labels there would cover each other).
LABEL_GAP = 0.015


def polytope_scale(polytope: Polytope, length: float = POLYTOPE_LENGTH) -> float:
    """``s`` [m per N]: the polytope's farthest vertex from the origin drawn ``length`` [m]
    away (1.0 for an empty polytope)."""
    farthest = float(np.max(np.linalg.norm(polytope.vertices, axis=1), initial=0.0))
    return length / farthest if farthest > 0.0 else 1.0


class CapacityScene(BudgetScene):
    """The budget's picture (:class:`statics.pictures.scenes.BudgetScene`) with the force
    polytope of a wrench capacity at the object (module docstring).

    Made by :func:`capacity_scene`; :meth:`update` shows another budget of the same
    configuration with the same polytope.
    """

    def __init__(
        self,
        robot: VisualRobot,
        budget: TorqueBudget,
        capacity: WrenchCapacity,
        polytope: Polytope | None = None,
        obj: RigidObject | None = None,
        camera: Camera | str = Camera.HAND,
        view_direction: Sequence[float] = (1.0, -1.0, 0.5),
        viewer: meshcat.Visualizer | None = None,
        full_meshes: bool = False,
        link_contacts: Sequence[DetectedContact] = (),
        length: float = POLYTOPE_LENGTH,
    ) -> None:
        if not np.array_equal(budget.q, capacity.q) or budget.robot != capacity.robot:
            raise InvalidValueError(
                "capacity",
                capacity.robot,
                f"the wrench capacity of the budget's {budget.robot} at q",
            )
        self.capacity = capacity
        self.polytope = capacity.force_polytope() if polytope is None else polytope
        self.polytope_scale = polytope_scale(self.polytope, length)
        super().__init__(
            robot, budget, obj, camera, view_direction, viewer, full_meshes, link_contacts
        )

    def update(self, budget: TorqueBudget, link_contacts: Sequence[DetectedContact] = ()) -> None:
        """Show ``budget`` (:meth:`BudgetScene.update`), then the polytope over it."""
        super().update(budget, link_contacts)
        self._draw_polytope()

    def _draw_polytope(self) -> None:
        """The hull, the axis extremes' labels and the force margin's arrow; an axis
        label within :data:`LABEL_GAP` of the margin's tip joins the margin's label."""
        c, s = self.capacity, self.polytope_scale
        centre = c.held.wMo.translation
        P = self.polytope
        self.add_polytope(POLYTOPE_NAME, centre + s * P.vertices, P.triangles, POLYTOPE_COLOR)
        margin = c.force_margin
        drawn = margin.status is not None and margin.value > 0.0
        tip = centre + s * margin.value * margin.weakest if drawn else np.full(3, np.inf)
        joined = []
        for i, label in enumerate(AXIS_LABELS[:6]):
            extent = c.axes.capacity(i)
            if extent.status not in (CapacityStatus.BOUNDED, CapacityStatus.UNBOUNDED):
                continue
            point = centre + s * extent.value * AXES[i, :3]
            more = "over " if extent.status is CapacityStatus.UNBOUNDED else ""
            text = f"{label} {more}{extent.value:.1f} N"
            self.add_marker(f"capacity/{label}", point, 0.004, WEAKEST_COLOR)
            if np.linalg.norm(point - tip) < LABEL_GAP:
                joined.append(text)
            else:
                self.add_label(f"capacity/{label}", point, text, "extent")
        if drawn:
            self.add_force_arrow(
                "capacity/weakest",
                centre,
                margin.weakest * margin.value,
                s,
                WEAKEST_COLOR,
                0.003,
                True,
            )
            text = f"weakest {margin.value:.1f} N" + "".join(f", {t}" for t in joined)
            self.add_label("capacity/weakest", tip, text, "margin")

    def legend(
        self, budget: TorqueBudget, scale: float, warnings: bool
    ) -> tuple[list[tuple[str, tuple[float, float, float] | str]], str, list[str]]:
        """The budget's legend with the polytope's entries and the margin in the title."""
        entries, title, notes = super().legend(budget, scale, warnings)
        margin = self.capacity.force_margin
        s = self.polytope_scale
        entries += [
            (
                "force polytope: the extra forces on the object it resists (world axes, at "
                f"its centre, no extra torque), {1e3 * s:.3g} mm per N",
                POLYTOPE_COLOR,
            ),
            ("force margin along the weakest direction, same scale", WEAKEST_COLOR),
        ]
        if not len(self.polytope.vertices):
            notes = [*notes, "No extra force is resisted: the force polytope is empty."]
        return entries, f"{title}; force margin {margin.value:.1f} N", notes


def capacity_scene(
    robot: VisualRobot,
    budget: TorqueBudget,
    capacity: WrenchCapacity,
    polytope: Polytope | None = None,
    obj: RigidObject | None = None,
    camera: Camera | str = Camera.HAND,
    view_direction: Sequence[float] = (1.0, -1.0, 0.5),
    viewer: meshcat.Visualizer | None = None,
    full_meshes: bool = False,
    link_contacts: Sequence[DetectedContact] = (),
) -> CapacityScene:
    """Picture of a wrench capacity (module docstring).

    Args:
        robot, budget, obj, camera, view_direction, viewer, full_meshes, link_contacts: as
            :func:`statics.pictures.scenes.budget_scene` takes them.
        capacity: :func:`statics.wrench_capacity` of the same robot at the budget's q.
        polytope: its :meth:`~statics.WrenchCapacity.force_polytope` (computed if None).

    Raises:
        InvalidValueError: a capacity of another robot or configuration than the budget's.
        SolverError: a support LP of the polytope failed.
    """
    return CapacityScene(
        robot,
        budget,
        capacity,
        polytope,
        obj,
        camera,
        view_direction,
        viewer,
        full_meshes,
        link_contacts,
    )
