"""Reports of the command line, usable from Python too: the torque budget and the
wrench capacity as text, and the hand-closing block (text and JSON) of
``statics budget --object``.

The JSON documents are :meth:`statics.TorqueBudget.to_dict` and
:meth:`statics.WrenchCapacity.to_dict`.
"""

from __future__ import annotations

import textwrap
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from robots.assembly import Assembly
from robots.survey import fingertip_candidates, link_geometries
from statics.manipulator.budget import BudgetOptions, CapacityStatus, TorqueBudget
from statics.manipulator.wrench_capacity import AXIS_LABELS, Margin, WrenchCapacity
from statics.sim.hold import HoldResult
from statics.types import HeldObject


def _table(rows: Sequence[Sequence[str]], header: Sequence[str], left: int = 0) -> str:
    """A text table; the first ``left`` columns (names) aligned left, the others right."""
    widths = [max(len(str(r[i])) for r in [header, *rows]) for i in range(len(header))]
    lines = ["  ".join(str(h).ljust(w) for h, w in zip(header, widths))]
    lines.append("  ".join("-" * w for w in widths))
    lines += [
        "  ".join(
            str(c).ljust(w) if i < left else str(c).rjust(w)
            for i, (c, w) in enumerate(zip(row, widths))
        )
        for row in rows
    ]
    return "\n".join(lines)


def _vector(values: Sequence[float] | np.ndarray, digits: int = 3) -> str:
    """``[a, b, c]`` to ``digits`` decimals, a value that rounds to zero as 0 (not -0)."""
    rounded = np.round(np.asarray(values, dtype=float), digits) + 0.0
    return "[" + ", ".join(f"{v:.{digits}f}" for v in rounded) + "]"


def _forces_line(b: TorqueBudget) -> str:
    """Which forces, and the cones they lie in."""
    name = b.options.objective.value.replace("_", "-")
    if not b.options.model.has_cone:
        return f"Forces: {name} (one attachment: its wrench is the load's)"
    same = (
        ""
        if b.options.objective.value == "min_norm" or not b.same_as_min_norm
        else (" (the same forces as min-norm)")
    )
    S, f_min = b.options.safety_factor, b.options.min_normal_force
    torsion = " and gamma/S" if b.options.model.has_torsion else ""
    return (
        f"Forces: {name}{same}, in the cones of mu/S{torsion}, safety factor S = {S:g}\n"
        f"  (friction use at most {100 / S:.0f} %), every normal force >= {f_min:g} N"
    )


def _header(b: TorqueBudget) -> list[str]:
    p = b.held.wMo.translation
    return [
        f"Torque budget: {b.robot} holding a {b.options.object_mass:.3f} kg object"
        + (f" ({b.held.description})" if b.held.description else ""),
        f"Object centre in the world frame: {_vector(p)} m",
        *textwrap.wrap(
            f"q (model order, rad or m): {_vector(b.q)}", width=100, subsequent_indent="  "
        ),
        _contacts_line(b.options, b.held),
        _forces_line(b),
        "",
    ]


def _contacts_line(options: BudgetOptions, held: HeldObject) -> str:
    """The contacts, their model and cones; a rigid attachment in words."""
    if not options.model.has_cone:
        names = ", ".join(c.name for c in held.contacts)
        what = "the object is bolted to the robot" if held.attached else "bolted contacts"
        return f"Contact model rigid: {what} at {names} (any wrench, no friction cone)"
    return (
        f"{len(held.contacts)} {options.model.value} contacts, mu = {options.mu:g}"
        + (f", gamma = {options.gamma:g} m" if options.model.has_torsion else "")
        + (
            f", {options.cone.value} {options.edges}-edge cones"
            if options.cone.polyhedral
            else ", exact friction cones"
        )
    )


def _groups(
    names: Sequence[str], fingers: Mapping[str, Sequence[str]] | None
) -> list[tuple[str, list[int]]]:
    """Joint indices grouped by finger (in the fingers' order); the others first, as the arm."""
    if not fingers:
        return [("", list(range(len(names))))]
    owner = {joint: finger for finger, joints in fingers.items() for joint in joints}
    groups = [("arm", [i for i, n in enumerate(names) if n not in owner])]
    groups += [
        (f"{finger} finger", [i for i, n in enumerate(names) if owner.get(n) == finger])
        for finger in fingers
    ]
    return [(label, rows) for label, rows in groups if rows]


def _joint_lines(b: TorqueBudget, fingers: Mapping[str, Sequence[str]] | None) -> list[str]:
    sources = list(dict.fromkeys(b.limits_source))
    rows = [
        (
            name,
            f"{g:+.3f}",
            f"{s:+.3f}",
            f"{t:+.3f}",
            f"{lim:.2f}",
            f"{100 * u:.1f} %",
            f"[{sources.index(src) + 1}]",
        )
        for name, g, s, t, lim, u, src in zip(
            b.joint_names,
            b.tau_gravity,
            b.tau_grasp,
            b.tau,
            b.limits,
            b.utilisation,
            b.limits_source,
        )
    ]
    header = ["joint", "gravity", "grasp", "total", "limit", "use", "source"]
    lines = _table(rows, header, left=1).split("\n")
    groups = _groups(b.joint_names, fingers)
    indent = "  " if groups[0][0] else ""  # rows under a finger's (or the arm's) name
    body = [indent + line for line in lines[:2]]
    for label, indices in groups:
        body += [f"{label}:"] if label else []
        body += [indent + lines[2 + i] for i in indices]
    return [
        *body,
        "Torques in N m (revolute joints), forces in N (prismatic joints), positive along",
        "each joint's axis: what the motor applies to hold the robot still, total = gravity",
        "+ grasp = g(q) + sum_i J_i^T F_i (F_i: the force finger i applies on the object).",
        "use = |total| / limit. Limit sources:",
        *(f"  [{i}] {src}" for i, src in enumerate(sources, start=1)),
        "",
    ]


def _attachment_lines(b: TorqueBudget) -> list[str]:
    """The wrench at each rigid attachment (no cone, no friction use)."""
    rows = [(c.name, c.frame, _vector(c.force[:3]), _vector(c.force[3:])) for c in b.contacts]
    return [
        _table(rows, ["attachment", "frame", "force [N]", "torque [N m]"], left=2),
        "What the robot applies on the object at the attachment, in the attachment's frame.",
        "",
    ]


def _contact_lines(b: TorqueBudget) -> list[str]:
    if not b.options.model.has_cone:
        return _attachment_lines(b)
    rows = []
    for c in b.contacts:
        f = c.force
        tangential = float(np.hypot(f[0], f[1])) if f.size >= 3 else 0.0
        rows.append(
            (
                c.name,
                c.frame,
                f"{c.normal_force:.3f}",
                f"{tangential:.3f}",
                f"{f[3]:+.4f}" if f.size == 4 else "-",
                "-" if c.unloaded else f"{100 * c.friction_utilisation:.1f} %",
                "unloaded" if c.unloaded else f"{round(c.cone_margin, 3) + 0.0:.3f}",  # no -0.000
            )
        )
    header = [
        "contact",
        "frame",
        "f_n [N]",
        "|f_t| [N]",
        "m_z [N m]",
        "friction use",
        "normal slack [N]",
    ]
    return [
        _table(rows, header, left=2),
        f"Friction use and normal slack against the true mu = {b.options.mu:g}"
        + (f", gamma = {b.options.gamma:g} m" if b.options.model.has_torsion else "")
        + ";\nnormal slack: how much f_n could drop before the contact slips [N].",
        "",
    ]


def _verdict_lines(b: TorqueBudget) -> list[str]:
    lines = [
        f"Status: {b.status.name}  most loaded joint: {b.most_loaded_joint} "
        f"at {100 * np.max(b.utilisation):.1f} % of its limit "
        f"(joint headroom {100 * b.margin:.1f} %)"
    ]
    if b.forces.status.name in ("MAX_ITER", "NUMERICAL_ERROR"):
        lines.append(
            f"The contact-force solver stopped with {b.forces.status.name}: "
            "the numbers above are not an answer"
        )
    names = [c.name for c in b.contacts]
    if b.hyperstatic and b.options.passive_internal_forces.value == "exclude":
        lines.append(b.passive_internal.sentence(names))
    elif b.hyperstatic:
        force, torsion = b.preload
        lines.append(
            f"Passive internal forces allowed: the forces rely on a preload of {force:.3f} N "
            f"and {torsion:.4f} N m that no joint sets ({b.passive_internal.example(names)})."
        )
    cap = b.capacity
    assumes = (
        f"forces chosen for the load in the cones of mu/S, S = {b.options.safety_factor:g},\n"
        f"  every normal force >= {b.options.min_normal_force:g} N"
    )
    if not b.options.model.has_cone:
        assumes = "the attachment resisting any wrench; only the joints bind"
    if cap.status is CapacityStatus.SOLVER_FAILED:
        lines.append(f"Capacity: {cap.binding}")
    else:
        unit = " kg" if cap.quantity == "mass" else " x task wrench"
        lines.append(
            f"Capacity: {cap.value:.3f}{unit} at this configuration ({assumes}), "
            f"bound by {cap.binding}"
        )
    return lines + _bracket_lines(b)


def _bracket_lines(b: TorqueBudget) -> list[str]:
    """The exact cones' bracket by the polygons, in words (nothing for polyhedral cones)."""
    if b.bracket is None:
        return []
    (inner, outer), (o_inner, o_outer) = b.bracket.capacity, b.bracket.objective
    name = {"min_norm": "|f| [N]", "torque_aware": "largest utilisation"}.get(
        b.options.objective.value, "smallest normal slack [N]"
    )
    return [
        f"Exact friction cones: capacity {b.capacity.value:.3f}, exact; "
        f"{b.bracket.edges}-edge polygons bracket it in [{inner:.3f}, {outer:.3f}] "
        f"(inner, outer); the forces' {name} {b.bracket.exact:.4f}, polygons "
        f"[{min(o_inner, o_outer):.4f}, {max(o_inner, o_outer):.4f}]"
    ]


def format_budget(b: TorqueBudget, fingers: Mapping[str, Sequence[str]] | None = None) -> str:
    """Human-readable report of a torque budget: header, joints, contacts, verdict.

    ``fingers`` maps each finger's name to its joints (root to tip), e.g.
    ``{t.name: t.joints for t in assembly.fingertips}``: the joint table is
    then grouped by finger, the other joints first as the arm.
    """
    return "\n".join(
        [*_header(b), *_joint_lines(b, fingers), *_contact_lines(b), *_verdict_lines(b)]
    )


def _capacity_header(c: WrenchCapacity) -> list[str]:
    o, p = c.options, c.held.wMo.translation
    u = f"{c.utilisation:.3f} (best forces, no extra load; held when <= 1)"
    if not np.isfinite(c.utilisation):
        u = "inf: no forces in the cones hold the object"
    if c.status.name == "SOLVER_FAILED":
        u = "undecided: the LP failed"
    torsion = " and gamma/S" if o.model.has_torsion else ""
    lines = [
        f"Wrench capacity: {c.robot} holding a {o.object_mass:.3f} kg object"
        + (f" ({c.held.description})" if c.held.description else ""),
        f"Object centre in the world frame: {_vector(p)} m",
        *textwrap.wrap(
            f"q (model order, rad or m): {_vector(c.q)}", width=100, subsequent_indent="  "
        ),
        _contacts_line(o, c.held),
    ]
    if o.model.has_cone:
        lines.append(
            f"Forces in the cones of mu/S{torsion}, safety factor S = {o.safety_factor:g}, "
            f"every normal force >= {o.min_normal_force:g} N"
        )
    task = " and the task load" if np.any(o.task_wrench) else ""
    return [
        *lines,
        f"Status: {c.status.name}  least utilisation u* = {u}",
        "",
        *textwrap.wrap(
            f"Largest extra load held on top of the object's weight{task}, along each world "
            "axis (forces at the object's centre, torques about it):",
            width=100,
        ),
    ]


def _axes_lines(c: WrenchCapacity) -> list[str]:
    """The axes table: the extra load along each axis, then what binds it (left-aligned)."""
    rows, binding = [], []
    for i, label in enumerate(AXIS_LABELS):
        extent = c.axes.capacity(i)
        unit = "N" if i < 6 else "N m"
        undecided = extent.status in (CapacityStatus.NONE, CapacityStatus.SOLVER_FAILED)
        rows.append((label, "-" if undecided else f"{extent.value:.3f} {unit}"))
        binding.append(extent.binding)
    lines = _table(rows, ["axis", "extra load"], left=1).split("\n")
    ends = ["bound by", "-" * max(len(b) for b in ["bound by", *binding]), *binding]
    return [f"{line}  {end}" for line, end in zip(lines, ends)] + [""]


def _margin_lines(m: Margin) -> list[str]:
    unit, name = m.part.unit, m.part.value.capitalize()
    if m.status is None:
        return [f"{name} margin: undecided (an LP of the search failed)"]
    if m.status.name == "NOT_INTERIOR" or not m.value > 0.0:
        return [
            f"{name} margin: 0 {unit}: some extra {m.part.value} in a direction is not resisted "
            f"at all ({m.binding.binding}; the search: {m.status.name.lower()})"
        ]
    lower = f"{m.lower:.4g}" if np.isfinite(m.lower) else "-inf"
    return [
        f"{name} margin: {m.value:.3f} {unit}: every extra {m.part.value} up to this, "
        "in any direction, is resisted",
        *textwrap.wrap(
            f"  weakest direction (world): {_vector(np.round(m.weakest, 3) + 0.0)}, "
            f"bound by {m.binding.binding}",
            width=100,
            subsequent_indent="    ",
        ),
        f"  bounds: {lower} <= margin <= {m.upper:.4g} {unit} ({m.status.name.lower()})",
    ]


def format_capacity(c: WrenchCapacity) -> str:
    """Human-readable report of a wrench capacity (:func:`statics.wrench_capacity`):
    header, the extra load along each world axis and what binds it, both margins."""
    return "\n".join(
        [
            *_capacity_header(c),
            *_axes_lines(c),
            *_margin_lines(c.force_margin),
            *_margin_lines(c.torque_margin),
        ]
    )


def format_closing(closing: Any) -> str:
    """Human-readable report of closing the hand on an object (a ``robots.HandClosing``)."""
    detection = closing.detection
    lines = [
        f"Closed the hand on a {detection.object.description} from its open configuration: "
        f"{closing.status.name} ({len(closing.reached)} of {len(closing.fingers)} fingers "
        f"reach it) in {1e3 * closing.time:.1f} ms",
        _table(
            [
                (f.name, f.status.name, f"{f.travel:.4f}", f"{1e3 * f.distance:+.4f}", f.geometry)
                for f in closing.fingers
            ],
            ["finger", "status", "travel", "distance [mm]", "nearest geometry"],
        ),
        f"Contacts (tolerance {1e3 * detection.tolerance:g} mm): {detection.status.name}, "
        f"{len(detection.contacts)} on fingertips, {len(detection.link_contacts)} on other links",
    ]
    lines += [
        f"WARNING: the object touches {c.link} ({c.geometry}, distance "
        f"{1e3 * c.distance:+.3f} mm), not a fingertip; that contact is not in the budget"
        for c in detection.link_contacts
    ]
    return "\n".join([*lines, ""])


def closing_dict(closing: Any) -> dict[str, Any]:
    """The ``"closing"`` block of ``statics budget --object --json`` (a ``robots.HandClosing``)."""
    return {
        "status": closing.status.name,
        "q": closing.q.tolist(),
        "fingers": [
            {"name": f.name, "status": f.status.name, "travel": f.travel}
            | {"distance": f.distance, "geometry": f.geometry}
            for f in closing.fingers
        ],
        "link_contacts": [c.link for c in closing.detection.link_contacts],
    }


def format_hold(hold: HoldResult) -> str:
    """The MuJoCo verdict in a few lines."""
    lines = [
        f"MuJoCo check ({hold.simulated_time:.2f} s simulated, mu = {hold.mu:g}, "
        f"gamma = {hold.gamma:g} m, condim {hold.condim}): {hold.status.name}",
        f"  largest drift of the object in the palm frame: "
        f"{1e3 * hold.max_translation_drift:.3f} mm, {np.rad2deg(hold.max_rotation_drift):.3f} deg "
        f"(held below {1e3 * hold.translation_threshold:g} mm and "
        f"{np.rad2deg(hold.rotation_threshold):g} deg)",
        f"  joint impedance kp = {hold.kp:g}, kd = {hold.kd:g}: its largest torque is "
        f"{100 * hold.feedback_ratio:.1f} % of the largest budget torque",
    ]
    lines += [
        f"  {name}: normal force {n_sim:.3f} N in MuJoCo, {n_budget:.3f} N in the budget"
        for name, n_sim, n_budget in zip(
            hold.contact_names, hold.normal_forces, hold.budget_normal_forces
        )
    ]
    if hold.saturated_joints:
        lines.append(f"  at their effort limit: {', '.join(hold.saturated_joints)}")
    return "\n".join(lines)


def format_robot(assembly: Assembly) -> str:
    """Joints, limits, links and their collision geometry, fingertips (or, without any,
    the frames that could be fingertips) and frames of a ``robots.Assembly``."""
    model = assembly.model
    joints = []
    for j in range(1, model.njoints):
        joint = model.joints[j]
        limit = source = urdf = "-"
        if joint.nv == 1:
            limit = f"{assembly.effort_limits[joint.idx_v]:g}"
            source = assembly.limits_source[joint.idx_v]
            urdf = f"{model.effortLimit[joint.idx_v]:g}"
        lower = model.lowerPositionLimit[joint.idx_q]
        upper = model.upperPositionLimit[joint.idx_q]
        joints.append(
            (model.names[j], joint.shortname(), f"[{lower:.3g}, {upper:.3g}]", limit, urdf, source)
        )
    tips = [
        (
            tip.name,
            tip.kind.value,
            tip.frame,
            f"r = {1e3 * tip.radius:g} mm"
            if tip.pad_size is None
            else f"{1e3 * tip.pad_size[0]:g} x {1e3 * tip.pad_size[1]:g} mm",
            ", ".join(tip.joints) or "- (rigid)",
            "yes" if tip.can_close else "no (rigid)",
        )
        for tip in assembly.fingertips
    ]
    tip_lines = _table(tips, ["fingertip", "kind", "frame", "size", "joints", "closes"], left=6)
    if not tips:
        candidates = [
            (c.frame, c.reason, ", ".join(c.joints) or "-")
            for c in fingertip_candidates(model, assembly.collision_model)
        ]
        tip_lines = (
            "No fingertips: a budget needs [[fingertips]] in the spec (docs/spec.md). "
            "Frames that could be fingertips:\n"
            + _table(candidates, ["frame", "why", "joints that move it"], left=3)
        )
    frames = sorted({frame.name for frame in model.frames} - {"universe"})
    header = assembly.name + (f": {assembly.description}\n" if assembly.description else ": ")
    geometries = link_geometries(model, assembly.collision_model)
    return "\n".join(
        [
            f"{header}nq = {model.nq}, nv = {model.nv}, "
            f"{assembly.collision_model.ngeoms} collision geometries",
            "",
            _table(joints, ["joint", "type", "range", "limit", "URDF", "limit source"], left=2),
            "",
            _table(geometries, ["link", "collision geometry", "shape"], left=3),
            "",
            tip_lines,
            "",
            f"Frames ({len(frames)}): " + ", ".join(frames),
        ]
    )
