"""Robot specs: an assembly described in a TOML file (or a mapping), with no Python.

A spec names the models (example-robot-data names or URDF files), where each is
mounted (the first one in the world, the others on the world or on a frame of the
parts above, each with an optional name prefix so that one model can be mounted
several times), the joints to lock, the fingertips, the effort limits with their
sources and the named configurations. Every key, its type, unit, default and
effect is listed in ``docs/spec.md``; :data:`SPEC_KEYS` is the list the parser
accepts (the reference is tested against it)::

    name = "my_robot"
    [[parts]]
    robot = "ur5"                  # or urdf = "arm.urdf" (relative to the spec file)
    xyz = [0.0, 0.0, 1.2]          # its pose in the world [m]
    rpy = [3.14159, 0.0, 0.0]      # [rad]: here hanging from the ceiling
    [[parts]]
    robot = "allegro_right_hand"
    parent_frame = "tool0"         # a frame of the parts above (default "world")
    prefix = "hand_"               # put in front of every joint, frame, geometry name
    [[fingertips]]
    name = "index"
    frame = "hand_link_3.0_tip"
    kind = "sphere"
    joints = ["hand_joint_0.0", "hand_joint_1.0"]   # optional: none for a rigid tip
    closing = { "hand_joint_1.0" = 1.0 }            # optional: how the finger closes
    [configurations.q_grasp]
    [configurations.q_open]

A spec is read in two steps. :func:`parse_spec` checks everything that can be
checked without the models (keys, types, numbers, lengths, angles, files): a
mistake there costs no URDF parse. :func:`build` then loads and mounts the
models, locks joints, adds the fingertips' contact frames (a pad, or a sphere
off its frame's origin, gets a frame ``<fingertip name>_<kind>``), and resolves
every frame and joint name. Every error names the spec, the key and what is
allowed (:class:`SpecError`, :class:`UnknownNameError` with close matches).
"""

from __future__ import annotations

import fnmatch
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import coal
import numpy as np
import pinocchio as pin

from robots.assembly import Assembly, closing_direction, configuration
from robots.fingertips import ContactKind, Fingertip
from robots.mounting import WORLD_FRAMES, mount, names, placed, prefixed, reduce
from robots.sources import MAX_URDF_BYTES, Models, load_robot, load_urdf, robot_names
from robots.tables import MAX_ANGLE, Table, read_spec
from statics.exceptions import (
    FileFormatError,
    InvalidValueError,
    PathError,
    UnknownNameError,
)
from statics.limits import MAX_LENGTH, MAX_LOAD
from statics.validation import JOINT_LIMIT_TOLERANCE, read_only

#: Where the built-in specs live (package data).
SPECS_DIR = Path(__file__).parent / "specs"
#: The fingertip keys that only some kinds take.
TIP_ONLY = {
    "radius": ("sphere",),
    "size": ("pad",),
    "normal": ("pad", "rigid"),
    "x_axis": ("pad", "rigid"),
    "joints": ("sphere", "pad"),
    "closing": ("sphere", "pad"),
}
#: Allowed values of a limit group's ``source``.
LIMIT_SOURCES = ("datasheet", "urdf", "user")
#: Prefix of ``limits_source`` for joints whose limit no spec group gives.
URDF_FALLBACK = "URDF value used, no datasheet value in the spec"
#: The keys the parser accepts, by table: ``""`` the top table, then each table's name
#: (``parts`` and the other arrays of tables: each entry). docs/spec.md lists the same.
SPEC_KEYS: dict[str, tuple[str, ...]] = {
    "": (
        "name",
        "description",
        "parts",
        "locked",
        "fingertips",
        "limits",
        "configurations",
        "placement",
    ),
    "parts": ("name", "robot", "urdf", "package_dirs", "prefix", "parent_frame", "xyz", "rpy"),
    "locked": ("joints", "at"),
    "fingertips": (
        "name",
        "frame",
        "kind",
        "radius",
        "xyz",
        "normal",
        "x_axis",
        "size",
        "joints",
        "closing",
    ),
    "limits": ("joints", "value", "source", "note"),
    "configurations": ("q_grasp", "q_open"),
    "placement": ("fingertips",),
}
#: Largest magnitude of a closing weight (they are normalised to a unit direction).
MAX_CLOSING_WEIGHT = 1e6


@dataclass(frozen=True, eq=False)
class PartSpec:
    """One ``[[parts]]`` entry, checked: which model, its label and prefix, where it goes."""

    table: Table
    label: str
    robot: str | None
    urdf: Path | None
    package_dirs: tuple[Path, ...]
    prefix: str
    parent_frame: str
    pose: pin.SE3


@dataclass(frozen=True, eq=False)
class TipSpec:
    """One ``[[fingertips]]`` entry, checked (names resolved later, on the model)."""

    table: Table
    name: str
    frame: str
    kind: ContactKind
    xyz: np.ndarray
    rotation: np.ndarray
    radius: float | None
    pad_size: tuple[float, float] | None
    joints: tuple[str, ...]
    closing: Table | None


@dataclass(frozen=True, eq=False)
class LimitSpec:
    """One ``[[limits]]`` group, checked."""

    table: Table
    joints: tuple[str, ...]
    value: float | None
    source: str
    note: str


@dataclass(frozen=True, eq=False)
class Spec:
    """A whole spec, checked as far as it can be without loading a model (:func:`parse_spec`)."""

    top: Table
    name: str
    description: str
    parts: tuple[PartSpec, ...]
    locked: Table | None
    fingertips: tuple[TipSpec, ...]
    limits: tuple[LimitSpec, ...]
    q_grasp: Table
    q_open: Table
    placement: tuple[str, ...] | None


def parse_spec(spec: object) -> Spec:
    """Read and check a spec (a TOML file path or a mapping) without loading any model.

    Raises:
        InvalidValueError: ``spec`` is neither a path nor a mapping.
        SpecError: a key is missing, unknown, of the wrong type or out of range, a
            name is used twice, a file is missing, not a regular file or too large.
        UnknownNameError: an unknown example-robot-data name or placement fingertip.
    """
    top, folder = read_spec(spec)
    top.check_keys(SPEC_KEYS[""])
    name = top.text("name", "the robot's name (a string)")
    description = top.text("description", "a one-line description (a string)", "")
    parts = tuple(
        parse_part(part, i, folder)
        for i, part in enumerate(top.tables("parts", "a list of [[parts]] tables"))
    )
    tips = tuple(parse_tip(tip) for tip in top.tables("fingertips", "[[fingertips]]", False))
    seen: dict[str, int] = {}
    for i, tip in enumerate(tips):
        if tip.name in seen:
            problem = f"{tip.name!r} used twice (also fingertips[{seen[tip.name]}])"
            raise tip.table.error("name", problem, "one name per fingertip")
        seen[tip.name] = i
    locked = None
    if "locked" in top.data:
        locked = top.table("locked")
        locked.check_keys(SPEC_KEYS["locked"])
        locked.strings("joints", "joint names or shell patterns")
        locked.table("at", default={}).values("an angle [rad] or a position [m]")
    limits = tuple(
        parse_limit(group) for group in top.tables("limits", "a list of [[limits]] tables", False)
    )
    configurations = top.table("configurations")
    configurations.check_keys(SPEC_KEYS["configurations"])
    q_grasp, q_open = (configurations.table(key) for key in ("q_grasp", "q_open"))
    for table in (q_grasp, q_open):
        table.values("an angle [rad] or a position [m]")
    return Spec(
        top, name, description, parts, locked, tips, limits, q_grasp, q_open, placement(top, seen)
    )


def placement(top: Table, fingertips: Mapping[str, int]) -> tuple[str, ...] | None:
    """The ``[placement]`` fingertips (None when absent), each a fingertip of the spec."""
    if "placement" not in top.data:
        return None
    table = top.table("placement")
    table.check_keys(SPEC_KEYS["placement"])
    hint = tuple(table.strings("fingertips", "fingertip names"))
    for tip_name in hint:
        if tip_name not in fingertips:
            raise unknown("fingertip", table, "fingertips", tip_name, sorted(fingertips))
    return hint


def unknown(kind: str, table: Table, key: str, name: str, available: Sequence[str]):
    """An :class:`UnknownNameError` whose kind says which spec and key."""
    return UnknownNameError(f"{kind} (in {table.source}, key {table.path(key)})", name, available)


def parse_part(part: Table, index: int, folder: Path) -> PartSpec:
    """One ``[[parts]]`` entry; its URDF and package folders are checked to exist."""
    part.check_keys(SPEC_KEYS["parts"])
    allowed = "exactly one of 'robot' (an example-robot-data name) and 'urdf' (a path)"
    if ("robot" in part.data) == ("urdf" in part.data):
        raise part.error("robot", "neither or both of 'robot' and 'urdf' given", allowed)
    robot = part.text("robot", allowed, None)
    urdf = None if robot is not None else folder / part.text("urdf", allowed)
    if robot is not None and robot not in robot_names():
        raise unknown("example-robot-data robot", part, "robot", robot, robot_names())
    if urdf is not None:
        check_urdf_file(part, urdf)
    if robot is not None and "package_dirs" in part.data:
        raise part.error("package_dirs", "given with 'robot'", "only with 'urdf'")
    dirs = tuple(folder / d for d in part.strings("package_dirs", "a list of folders", []))
    for d in dirs:
        if not d.is_dir():
            raise part.error("package_dirs", f"{str(d)!r} is not a folder", "existing folders")
    label_default = robot if robot is not None else Path(str(urdf)).stem
    label = part.text("name", "a label for the part (a string), used in messages", label_default)
    prefix = part.text("prefix", "a string put in front of the part's names", "")
    parent = part.text("parent_frame", "a frame of the parts above, or 'world'", "world")
    if index == 0 and parent not in WORLD_FRAMES:
        raise part.error(
            "parent_frame", f"{parent!r} for the first part", "'world' (or 'universe')"
        )
    xyz = part.vector("xyz", 3, default=(0.0, 0.0, 0.0))
    rpy = part.vector("rpy", 3, default=(0.0, 0.0, 0.0), bound=MAX_ANGLE, unit="rad")
    pose = pin.SE3(pin.rpy.rpyToMatrix(rpy), xyz)
    return PartSpec(part, label, robot, urdf, dirs, prefix, parent, pose)


def check_urdf_file(part: Table, urdf: Path) -> None:
    """The URDF exists, is a regular file and is not too large (it is parsed later)."""
    allowed = f"the path of a URDF file (at most {MAX_URDF_BYTES} bytes)"
    if not urdf.exists():
        raise part.error("urdf", f"{str(urdf)!r} does not exist", allowed)
    if not urdf.is_file():
        raise part.error("urdf", f"{str(urdf)!r} is not a regular file", allowed)
    if urdf.stat().st_size > MAX_URDF_BYTES:
        raise part.error("urdf", f"{str(urdf)!r} has {urdf.stat().st_size} bytes", allowed)


def parse_tip(tip: Table) -> TipSpec:
    """One ``[[fingertips]]`` entry (its contact geometry and joints, by name)."""
    tip.check_keys(SPEC_KEYS["fingertips"])
    name = tip.text("name", "a fingertip name (a non-empty string)")
    if not name:
        raise tip.error("name", "empty", "a non-empty string")
    frame = tip.text("frame", "a frame (link or joint) of the model")
    kinds = "'sphere', 'pad' or 'rigid'"
    kind_name = tip.text("kind", kinds)
    if kind_name not in ("sphere", "pad", "rigid"):
        raise tip.error("kind", repr(kind_name), kinds)
    kind = ContactKind(kind_name)
    xyz = tip.vector("xyz", 3, default=(0.0, 0.0, 0.0))
    rotation, radius, pad_size = np.eye(3), None, None
    for key, only in TIP_ONLY.items():
        if key in tip.data and kind_name not in only:
            allowed = " or ".join(repr(k) for k in only)
            raise tip.error(key, f"given for a {kind_name}", f"only for kind = {allowed}")
    if kind is ContactKind.RIGID and "x_axis" in tip.data and "normal" not in tip.data:
        raise tip.error("x_axis", "given without 'normal'", "both, or neither (the frame's axes)")
    if kind is ContactKind.RIGID and "normal" in tip.data:
        rotation = contact_rotation(tip, tip.vector("normal", 3, unit="any unit"))
    if kind is ContactKind.PAD:
        rotation = contact_rotation(tip, tip.vector("normal", 3, unit="any unit"))
        size = tip.vector("size", 2)
        if np.any(size <= 0.0):
            raise tip.error("size", f"{size.tolist()}", "two full extents > 0 [m] (x, then y)")
        pad_size = (float(size[0]), float(size[1]))
    elif "radius" in tip.data:
        radius = tip.number("radius", f"a radius in (0, {MAX_LENGTH:g}] m", high=MAX_LENGTH)
        if radius <= 0.0:
            raise tip.error("radius", repr(radius), f"a radius in (0, {MAX_LENGTH:g}] m")
    joints = tuple(tip.strings("joints", "joint names or shell patterns", []))
    closing = None
    if "closing" in tip.data:
        closing = tip.table("closing")
        allowed = f"a weight per joint in [-{MAX_CLOSING_WEIGHT:g}, {MAX_CLOSING_WEIGHT:g}]"
        weights = closing.values(allowed, -MAX_CLOSING_WEIGHT, MAX_CLOSING_WEIGHT)
        if not any(weights.values()):
            raise tip.error(
                "closing", repr(weights), "a non-zero weight on some joint (omit it: rigid)"
            )
    return TipSpec(tip, name, frame, kind, xyz, rotation, radius, pad_size, joints, closing)


def contact_rotation(tip: Table, normal: np.ndarray) -> np.ndarray:
    """Rotation whose z axis is ``normal`` and x axis the spec's ``x_axis`` made orthogonal
    (default: the frame axis most orthogonal to the normal)."""
    scale = float(np.max(np.abs(normal)))
    if scale < 1e-9:
        raise tip.error("normal", f"{normal.tolist()} has zero length", "a non-zero vector")
    z = normal / scale
    z /= np.linalg.norm(z)
    x = tip.vector("x_axis", 3, default=np.eye(3)[int(np.argmin(np.abs(z)))], unit="any unit")
    scale = float(np.max(np.abs(x)))
    x = x / scale if scale > 0.0 else x
    x = x - (x @ z) * z
    if np.linalg.norm(x) < 1e-6:
        raise tip.error("x_axis", "parallel to the normal", "a vector not parallel to 'normal'")
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def parse_limit(group: Table) -> LimitSpec:
    """One ``[[limits]]`` group."""
    group.check_keys(SPEC_KEYS["limits"])
    joints = tuple(group.strings("joints", "joint names or shell patterns"))
    source = group.text("source", " or ".join(LIMIT_SOURCES))
    if source not in LIMIT_SOURCES:
        raise group.error("source", repr(source), " or ".join(LIMIT_SOURCES))
    note = group.text("note", "where the value comes from (a string)", "")
    value = None
    if "value" in group.data:
        allowed = f"a limit in (0, {MAX_LOAD:g}] [N m or N]"
        value = group.number("value", allowed, high=MAX_LOAD)
        if value <= 0.0:
            raise group.error("value", repr(value), allowed)
    return LimitSpec(group, joints, value, source, note)


def build(spec: Spec, name: str | None = None) -> Assembly:
    """The :class:`Assembly` of a parsed spec: models loaded, mounted and locked,
    fingertips added, limits and configurations resolved.

    Raises:
        SpecError: a URDF or mesh that does not parse (naming the file), clashing
            names, a configuration or locked value outside its joint's range, a
            fingertip's geometry that cannot be read, a joint in two limit groups.
        UnknownNameError: an unknown frame or joint name (with close matches).
    """
    models = lock(spec, assemble(spec))
    model = models.model
    tips: list[Fingertip] = []
    used: dict[int, int] = {}
    for i, tip in enumerate(spec.fingertips):
        tips.append(fingertip(models, tip, used, i))
    limits, sources = effort_limits(model, spec)
    q = {}
    for table in (spec.q_grasp, spec.q_open):
        given = joint_values(model, table)
        q[table.key] = configuration(model, given)
        check_in_range(model, table, q[table.key], given)
    return Assembly(
        name=spec.name if name is None else name,
        model=model,
        collision_model=models.collision,
        visual_model=models.visual,
        fingertips=tuple(tips),
        effort_limits=limits,
        limits_source=sources,
        q_grasp=q[spec.q_grasp.key],
        q_open=q[spec.q_open.key],
        placement_fingertips=spec.placement,
        description=spec.description,
    )


def assemble(spec: Spec) -> Models:
    """Every part loaded, prefixed and mounted where the spec says, in order."""
    owners: dict[tuple[str, str], int] = {}
    first = spec.parts[0]
    mounted = placed(prefixed(load_part(first), first.prefix), first.pose)
    check_clashes(spec.parts, 0, mounted, owners)
    for index, part in enumerate(spec.parts[1:], start=1):
        models = prefixed(load_part(part), part.prefix)
        parent = 0
        if part.parent_frame not in WORLD_FRAMES:
            parent = frame_id(mounted.model, part.table, "parent_frame", part.parent_frame)
        check_clashes(spec.parts, index, models, owners)
        try:
            mounted = mount(mounted, models, parent, part.pose)
        except ValueError as error:  # pin.appendModel's
            raise part.table.error(
                "robot" if part.robot else "urdf",
                f"Pinocchio cannot mount {part.label!r} ({' '.join(str(error).split())})",
                "a model Pinocchio can append to the parts above",
            ) from None
    return mounted


def load_part(part: PartSpec) -> Models:
    """The models of one part (example-robot-data, or its URDF and meshes)."""
    if part.robot is not None:
        return load_robot(part.robot)
    try:
        return load_urdf(str(part.urdf), [str(d) for d in part.package_dirs])
    except (FileFormatError, PathError) as error:
        raise part.table.error(
            "urdf", f"({part.label!r}) {error}", "a URDF that Pinocchio reads, with its meshes"
        ) from None


def check_clashes(
    parts: Sequence[PartSpec], index: int, models: Models, owners: dict[tuple[str, str], int]
) -> None:
    """Record the names of part ``index``; :class:`SpecError` if one is a name of a part above."""
    part = parts[index]
    new = list(names(models))
    clashes = [entry for entry in new if entry in owners]
    if clashes:
        other = parts[owners[clashes[0]]]
        shown = ", ".join(f"{kind} {name!r}" for kind, name in clashes[:4])
        more = f" and {len(clashes) - 4} more" if len(clashes) > 4 else ""
        raise part.table.error(
            "prefix",
            f"names of parts[{index}] ({part.label!r}) clash with those of "
            f"parts[{owners[clashes[0]]}] ({other.label!r}): {shown}{more}",
            f'a prefix on one of them (e.g. prefix = "p{index}_") that makes every '
            "joint, frame and geometry name unique",
        )
    owners.update({entry: index for entry in new})


def frame_id(model: pin.Model, table: Table, key: str, name: str) -> int:
    """Index of the frame called ``name`` (the link's, where a joint frame has the same name)."""
    ids = [i for i, frame in enumerate(model.frames) if frame.name == name]
    if not ids:
        raise unknown("frame", table, key, name, [f.name for f in model.frames])
    bodies = [i for i in ids if model.frames[i].type == pin.FrameType.BODY]
    return (bodies or ids)[0]


def joint_names(model: pin.Model, table: Table, key: str, patterns: Sequence[str]) -> list[str]:
    """Joint names matching ``patterns`` (exact names or shell patterns), in order, each once."""
    names_ = list(model.names)[1:]
    found: list[str] = []
    for pattern in patterns:
        matches = fnmatch.filter(names_, pattern) if set("*?[") & set(pattern) else [pattern]
        if not matches or matches[0] not in names_:
            raise unknown("joint", table, key, pattern, names_)
        for joint in matches:
            if joint in found:
                raise table.error(key, f"joint {joint!r} listed twice", "each joint once")
            found.append(joint)
    return found


def one_dof(model: pin.Model, table: Table, key: str, joint: str) -> int:
    """Velocity index of a one-dof joint."""
    joint_model = model.joints[model.getJointId(joint)]
    if joint_model.nv != 1:
        raise table.error(key, f"joint {joint!r} has {joint_model.nv} dofs", "one-dof joints")
    return joint_model.idx_v


def joint_values(model: pin.Model, table: Table) -> dict[str, float]:
    """``{joint: value}`` of a table of one-dof joint values (checked finite when parsed)."""
    names_ = list(model.names)[1:]
    result = {}
    for joint in table.data:
        if joint not in names_:
            raise unknown("joint", table, joint, joint, names_)
        one_dof(model, table, joint, joint)
        result[joint] = float(table.data[joint])
    return result


def check_in_range(
    model: pin.Model,
    table: Table,
    q: np.ndarray,
    given: Mapping[str, float],
    only: Sequence[str] | None = None,
) -> None:
    """Every one-coordinate joint of ``q`` (of ``only``, default all) within its position
    limits; else a :class:`SpecError` naming the joint, its value and its range."""
    for j in range(1, model.njoints):
        joint = model.joints[j]
        name = model.names[j]
        if joint.nq != 1 or (only is not None and name not in only):
            continue
        value = float(q[joint.idx_q])
        low = float(model.lowerPositionLimit[joint.idx_q])
        high = float(model.upperPositionLimit[joint.idx_q])
        if low - JOINT_LIMIT_TOLERANCE <= value <= high + JOINT_LIMIT_TOLERANCE:
            continue
        unit = "m" if "Prismatic" in joint.shortname() else "rad"
        what = "" if name in given else " (not set: its neutral value)"
        raise table.error(
            name,
            f"joint {name!r} = {value:g}{what} is outside its range [{low:.6g}, {high:.6g}] {unit}",
            f"a value in [{low:.6g}, {high:.6g}] (statics robot describe lists every range)",
        )


def lock(spec: Spec, models: Models) -> Models:
    """The models with the ``[locked]`` joints removed (``pin.buildReducedModel``) at their
    ``at`` values (default neutral), each within its range."""
    if spec.locked is None:
        return models
    locked = spec.locked
    model = models.model
    joints = joint_names(model, locked, "joints", locked.strings("joints", "joint names"))
    at = locked.table("at", default={})
    for joint in at.data:
        if joint not in joints:
            raise unknown("locked joint", locked, "at", joint, joints)
    given = joint_values(model, at)
    q_ref = configuration(model, given)
    check_in_range(model, at, q_ref, given, joints)
    try:
        return reduce(models, [model.getJointId(joint) for joint in joints], q_ref)
    except ValueError as error:  # pin.buildReducedModel's
        raise locked.error(
            "joints",
            f"Pinocchio cannot lock them in this model ({' '.join(str(error).split())})",
            "joints Pinocchio can lock (or no [locked] table)",
        ) from None


def collision_radius(models: Models, tip: TipSpec, fid: int) -> float:
    """Radius of the one collision sphere on frame ``fid`` centred at the tip's ``xyz``."""
    model = models.model
    frame = model.frames[fid]
    spheres = [
        g
        for g in models.collision.geometryObjects
        if g.parentFrame == fid and isinstance(g.geometry, coal.Sphere)
    ]
    centred = [
        g
        for g in spheres
        if np.linalg.norm(frame.placement.actInv(g.placement).translation - tip.xyz) < 1e-9
    ]
    if len(centred) != 1:
        raise tip.table.error(
            "radius",
            f"missing, and frame {frame.name!r} has {len(spheres)} collision spheres, "
            f"{len(centred)} centred at xyz = {tip.xyz.tolist()} (one is needed to read "
            "the radius)",
            "a radius > 0 [m]",
        )
    return float(centred[0].geometry.radius)


def fingertip(models: Models, tip: TipSpec, used: dict[int, int], index: int) -> Fingertip:
    """The fingertip of one ``[[fingertips]]`` entry; adds its contact frame
    ``<name>_<kind>`` to the model for a pad or an off-centre sphere."""
    model = models.model
    fid = frame_id(model, tip.table, "frame", tip.frame)
    radius = 0.0
    if tip.kind is ContactKind.SPHERE:
        radius = tip.radius if tip.radius is not None else collision_radius(models, tip, fid)
    turned = np.any(tip.rotation != np.eye(3))
    if tip.kind is ContactKind.PAD or np.any(tip.xyz != 0.0) or turned:
        contact_name = f"{tip.name}_{tip.kind.value}"
        if model.existFrame(contact_name):
            raise tip.table.error(
                "name",
                f"its contact frame {contact_name!r} is already a frame of the model",
                "a fingertip name whose '<name>_<kind>' frame is new",
            )
        parent = model.frames[fid]
        fid = model.addFrame(
            pin.Frame(
                contact_name,
                parent.parentJoint,
                fid,
                parent.placement * pin.SE3(tip.rotation, tip.xyz),
                pin.FrameType.OP_FRAME,
            )
        )
    elif fid in used:
        raise tip.table.error(
            "frame",
            f"{tip.frame!r} is already the contact frame of fingertips[{used[fid]}]",
            "a frame of its own, or an xyz offset (its own frame is then added)",
        )
    used[fid] = index
    joints = joint_names(model, tip.table, "joints", tip.joints)
    for joint in joints:
        one_dof(model, tip.table, "joints", joint)
    direction = np.zeros(model.nv)
    if tip.closing is not None:
        for joint in tip.closing.data:
            if joint not in joints:
                raise unknown(
                    "closing joint (one of 'joints')", tip.table, "closing", joint, joints
                )
        direction = closing_direction(model, tip.closing.values("a weight"))
    return Fingertip(
        name=tip.name,
        frame=model.frames[fid].name,
        frame_id=fid,
        kind=tip.kind,
        radius=radius,
        pad_size=tip.pad_size,
        joints=tuple(joints),
        closing_direction=read_only(direction),
    )


def effort_limits(model: pin.Model, spec: Spec) -> tuple[np.ndarray, tuple[str, ...]]:
    """Limits (nv,) and their sources: the spec's groups, the URDF's values elsewhere (flagged).

    Raises:
        SpecError: a joint in two groups, or a joint whose limit would not be > 0 (a URDF
            effort of 0 or none, and no group giving a value).
    """
    limits = np.array(model.effortLimit, dtype=float)
    sources = [URDF_FALLBACK] * model.nv
    seen: set[str] = set()
    for group in spec.limits:
        joints = joint_names(model, group.table, "joints", group.joints)
        for joint in joints:
            if joint in seen:
                raise group.table.error(
                    "joints", f"joint {joint!r} listed twice", "each joint once"
                )
            seen.add(joint)
            index = one_dof(model, group.table, "joints", joint)
            if group.value is None:
                sources[index] = f"{group.source}: {group.note} (the URDF value)"
            else:
                limits[index] = group.value
                sources[index] = f"{group.source}: {group.note}"
    unusable = [
        model.names[j]
        for j in range(1, model.njoints)
        for i in range(model.joints[j].idx_v, model.joints[j].idx_v + model.joints[j].nv)
        if not 0.0 < limits[i] <= MAX_LOAD
    ]
    if unusable:
        shown = ", ".join(repr(n) for n in dict.fromkeys(unusable))
        raise spec.top.error(
            "limits",
            f"joints {shown} have no usable effort limit (the URDF's is 0, missing or "
            "infinite, and no [[limits]] group gives a value)",
            f"a [[limits]] group with a value in (0, {MAX_LOAD:g}] for them",
        )
    return read_only(limits), tuple(sources)


def from_spec(spec: str | os.PathLike | Mapping[str, Any], name: str | None = None) -> Assembly:
    """Build the :class:`Assembly` a spec describes (``docs/spec.md``; module docstring).

    Args:
        spec: path of a TOML file, or the same content as a mapping (paths in it
            relative to the current folder).
        name: the assembly's name (default: the spec's ``name``).

    Raises:
        InvalidValueError: ``spec`` is neither a path nor a mapping, or ``name`` is
            neither a string nor None.
        SpecError: a key is missing, unknown, of the wrong type or out of range, a
            file is missing or does not parse, names clash (see :func:`parse_spec`,
            :func:`build`).
        UnknownNameError: an unknown robot, frame or joint name (with close matches).
    """
    if name is not None and not isinstance(name, str):
        raise InvalidValueError("name", name, "a string, or None for the spec's name")
    return build(parse_spec(spec), name)


def builtin_specs() -> dict[str, Path]:
    """The spec files shipped with the package, by file stem."""
    return {path.stem: path for path in sorted(SPECS_DIR.glob("*.toml"))}
