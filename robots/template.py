"""A starting spec for any example-robot-data robot or URDF (``statics robot init``).

:func:`starter_spec` returns the spec as a mapping: the model (and a hand
mounted on the arm's end frame, with a prefix where their names clash), a free
base locked, every one-dof joint in a ``[[limits]]`` group whose values are the
URDF's, flagged ``source = "urdf"`` (joints whose URDF effort is 0 or missing get
a placeholder of 1, flagged ``PLACEHOLDER``), and ``q_grasp`` and ``q_open`` at
the neutral configuration (moved into the joint limits where neutral is outside
them). It has no fingertips: :func:`robots.from_spec` accepts it (``statics robot
describe`` shows it), budgets ask for fingertips. :func:`starter_spec_toml` writes
the same spec as commented TOML, with the fingertip candidates
(:func:`robots.fingertip_candidates`) as commented ``[[fingertips]]`` entries.
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from robots.mounting import names, prefixed
from robots.sources import Models, load_models, robot_names
from robots.survey import FingertipCandidate, end_frame, fingertip_candidates, leaf_links
from statics.exceptions import InvalidValueError
from statics.limits import MAX_LOAD

#: Prefix given to the hand's names when they clash with the arm's.
HAND_PREFIX = "hand_"
#: Effort limit [N m or N] written for joints whose URDF gives none (flagged PLACEHOLDER).
PLACEHOLDER_LIMIT = 1.0


@dataclass(frozen=True, eq=False)
class Draft:
    """A starting spec and what its TOML comments on: the spec (a mapping), the models of
    its parts (the hand's prefixed), the fingertip candidates of the last part, and the
    arm's leaf links (where a hand could be mounted; empty without a hand)."""

    spec: dict[str, Any]
    models: tuple[Models, ...]
    candidates: tuple[FingertipCandidate, ...]
    end_frames: tuple[str, ...]


def source_entry(source: str | os.PathLike, argument: str = "arm") -> dict[str, str]:
    """``{"robot": name}`` or ``{"urdf": absolute path}`` of a model source."""
    if not isinstance(source, (str, os.PathLike)) or not os.fspath(source):
        raise InvalidValueError(argument, source, "an example-robot-data name or a URDF path")
    text = str(os.fspath(source))
    if text in robot_names():
        return {"robot": text}
    return {"urdf": str(Path(text).resolve())}


def stem(source: str | os.PathLike) -> str:
    """A spec name made of a source's name (letters, digits and underscores)."""
    return re.sub(r"\W", "_", Path(os.fspath(source)).stem) or "robot"


def draft(arm: str | os.PathLike, hand: str | os.PathLike | None = None) -> Draft:
    """The starting spec of ``arm`` (and ``hand`` on its end frame), with what
    :func:`starter_spec_toml` comments on (see the module docstring)."""
    parts = [source_entry(arm)]
    models = [load_models(arm)]
    end_frames: tuple[str, ...] = ()
    if hand is not None:
        parts.append(source_entry(hand, "hand"))
        hand_models = load_models(hand)
        frame = end_frame(models[0].model)
        parts[1]["parent_frame"] = frame
        end_frames = tuple(models[0].model.frames[f].name for f in leaf_links(models[0].model))
        if set(names(models[0])) & set(names(hand_models)):
            parts[1]["prefix"] = HAND_PREFIX
            hand_models = prefixed(hand_models, HAND_PREFIX)
        models.append(hand_models)
    name = stem(arm) if hand is None else f"{stem(arm)}_{stem(hand)}"
    description = "starting spec (statics robot init): URDF effort limits, no fingertips yet"
    spec: dict[str, Any] = {"name": name, "description": description, "parts": parts}
    roots = [j for m in models for j in root_joints(m.model)]
    if roots:
        spec["locked"] = {"joints": roots}
    kept = [j for m in models for j in one_dof_joints(m.model) if j not in roots]
    efforts = {j: e for m in models for j, e in efforts_of(m.model)}
    groups = limit_groups(kept, efforts)
    if groups:
        spec["limits"] = groups
    q = {j: v for m in models for j, v in neutral_in_limits(m.model) if j in kept}
    spec["configurations"] = {"q_grasp": dict(q), "q_open": dict(q)}
    candidates = tuple(c for m in models[-1:] for c in fingertip_candidates(m.model, m.collision))
    return Draft(spec, tuple(models), candidates, end_frames)


def root_joints(model: pin.Model) -> list[str]:
    """Joints with several dofs hanging from the world (a free-flying base)."""
    return [
        model.names[j]
        for j in range(1, model.njoints)
        if model.parents[j] == 0 and model.joints[j].nv > 1
    ]


def one_dof_joints(model: pin.Model) -> list[str]:
    """The one-dof joints, in model order."""
    return [model.names[j] for j in range(1, model.njoints) if model.joints[j].nv == 1]


def efforts_of(model: pin.Model) -> Iterator[tuple[str, float]]:
    """``(joint, URDF effort limit)`` of the one-dof joints."""
    for j in range(1, model.njoints):
        if model.joints[j].nv == 1:
            yield model.names[j], float(model.effortLimit[model.joints[j].idx_v])


def limit_groups(joints: list[str], efforts: dict[str, float]) -> list[dict[str, Any]]:
    """One group with the URDF's values (flagged), one with placeholders where it has none."""
    usable = [j for j in joints if 0.0 < efforts[j] <= MAX_LOAD]
    missing = [j for j in joints if j not in usable]
    groups: list[dict[str, Any]] = []
    if usable:
        note = "URDF effort limits, not checked against a datasheet: replace them"
        groups.append({"joints": usable, "source": "urdf", "note": note})
    if missing:
        note = "PLACEHOLDER: the URDF gives no effort limit for these joints; set the motors'"
        groups.append(
            {"joints": missing, "value": PLACEHOLDER_LIMIT, "source": "user", "note": note}
        )
    return groups


def neutral_in_limits(model: pin.Model) -> Iterator[tuple[str, float]]:
    """``(joint, value)``: each one-dof joint's neutral value, moved into its limits."""
    neutral = pin.neutral(model)
    for j in range(1, model.njoints):
        joint = model.joints[j]
        if joint.nv != 1:
            continue
        if joint.nq == 2:  # unbounded revolute: (cos, sin)
            yield model.names[j], 0.0
            continue
        low = model.lowerPositionLimit[joint.idx_q]
        high = model.upperPositionLimit[joint.idx_q]
        yield model.names[j], float(np.clip(neutral[joint.idx_q], low, high))


def starter_spec(arm: str | os.PathLike, hand: str | os.PathLike | None = None) -> dict[str, Any]:
    """A starting spec (a mapping for :func:`robots.from_spec`) of an example-robot-data
    robot or URDF ``arm``, with ``hand`` (the same kinds of source) mounted on its end
    frame at the identity (see the module docstring).

    Raises:
        InvalidValueError: a source is not a non-empty string or path.
        UnknownNameError: neither an example-robot-data name nor an existing file.
        PathError, FileFormatError: a URDF that cannot be read (naming the file).
    """
    return draft(arm, hand).spec


def toml_value(value: Any) -> str:
    """A TOML literal of a string, number or list of them."""
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    return repr(float(value)) if isinstance(value, float) else repr(value)


def toml_key(key: str) -> str:
    """A bare TOML key where it can be one, else a quoted one."""
    return key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else json.dumps(key)


def starter_spec_toml(arm: str | os.PathLike, hand: str | os.PathLike | None = None) -> str:
    """:func:`starter_spec` as commented TOML (what ``statics robot init`` prints), the
    fingertip candidates as commented ``[[fingertips]]`` entries."""
    d = draft(arm, hand)
    spec = d.spec
    lines = [
        f"# A starting spec for {spec['name']}, written by `statics robot init`.",
        "# Every key is described in docs/spec.md. Check it with `statics robot describe",
        "# FILE`; a budget needs [[fingertips]]: uncomment and complete the candidates below.",
        f"name = {toml_value(spec['name'])}",
        f"description = {toml_value(spec['description'])}",
    ]
    lines += part_lines(spec["parts"], d.end_frames)
    if "locked" in spec:
        lines += ["", "[locked]  # a free-flying base, fixed in the world at neutral"]
        lines.append(f"joints = {toml_value(spec['locked']['joints'])}")
    lines += candidate_lines(d.candidates)
    lines += limit_lines(spec.get("limits", []), d.models)
    lines += configuration_lines(spec["configurations"], d.models)
    return "\n".join(lines) + "\n"


def part_lines(parts: list[dict[str, str]], end_frames: tuple[str, ...]) -> list[str]:
    """The ``[[parts]]`` tables, with the poses to measure commented."""
    lines = ["", "[[parts]]"]
    lines += [f"{key} = {toml_value(value)}" for key, value in parts[0].items()]
    lines += [
        "xyz = [0.0, 0.0, 0.0]  # its pose in the world [m]",
        "rpy = [0.0, 0.0, 0.0]  # [rad]",
    ]
    if len(parts) > 1:
        lines += ["", "[[parts]]"]
        lines += [f"{key} = {toml_value(value)}" for key, value in parts[1].items()]
        if end_frames:
            lines.append(f"# the arm's leaf links: {', '.join(end_frames)}")
        lines += [
            "xyz = [0.0, 0.0, 0.0]  # the hand's root in parent_frame [m]: measure it",
            "rpy = [0.0, 0.0, 0.0]  # [rad]",
        ]
    return lines


def candidate_lines(candidates: tuple[FingertipCandidate, ...]) -> list[str]:
    """The fingertip candidates as commented ``[[fingertips]]`` entries."""
    lines = ["", "# Fingertip candidates (leaf links, links with a collision sphere):"]
    taken: set[str] = set()
    for c in candidates:
        name = re.sub(r"\W", "_", c.frame)
        while name in taken:
            name += "_"
        taken.add(name)
        lines += ["#", "# [[fingertips]]", f"# name = {toml_value(name)}"]
        lines.append(f"# frame = {toml_value(c.frame)}")
        if c.radius is not None:
            lines.append(f'# kind = "sphere"  # {c.reason}: the radius is read from it')
            if c.centre is not None and any(abs(x) > 1e-9 for x in c.centre):
                lines.append(f"# xyz = {toml_value([round(x, 6) for x in c.centre])}")
        else:
            lines += [
                f'# kind = "pad"  # {c.reason}',
                "# xyz = [0.0, 0.0, 0.0]  # the pad face's centre in the frame [m]",
                "# normal = [0.0, 0.0, 1.0]  # its inward normal: measure it",
                "# size = [0.02, 0.02]  # full extents along its x and y axes [m]",
            ]
        if c.joints:
            lines.append(f"# joints = {toml_value(list(c.joints))}")
            lines.append(
                f"# closing = {{ {toml_key(c.joints[-1])} = 1.0 }}  # the sign that closes it"
            )
    return lines


def limit_lines(groups: list[dict[str, Any]], models: tuple[Models, ...]) -> list[str]:
    """The ``[[limits]]`` groups, each joint's URDF value in a comment."""
    efforts = {j: e for m in models for j, e in efforts_of(m.model)}
    lines = []
    for group in groups:
        lines += ["", "[[limits]]", f"joints = {toml_value(group['joints'])}"]
        if "value" in group:
            lines.append(f"value = {toml_value(group['value'])}  # [N m or N]")
        lines += [f"source = {toml_value(group['source'])}", f"note = {toml_value(group['note'])}"]
        lines += [f"# {j}: URDF {efforts[j]:g}" for j in group["joints"]]
    return lines


def configuration_lines(
    configurations: dict[str, dict[str, float]], models: tuple[Models, ...]
) -> list[str]:
    """``q_grasp`` and ``q_open``, each joint's range in a comment."""
    ranges = {}
    for m in models:
        model = m.model
        for j in range(1, model.njoints):
            joint = model.joints[j]
            if joint.nv == 1 and joint.nq == 1:
                low, high = (
                    model.lowerPositionLimit[joint.idx_q],
                    model.upperPositionLimit[joint.idx_q],
                )
                ranges[model.names[j]] = f"[{low:.6g}, {high:.6g}]"
    lines = []
    for key, values in configurations.items():
        lines += ["", f"[configurations.{key}]  # neutral (within the limits): set the grasp"]
        lines += [
            f"{toml_key(j)} = {toml_value(v)}  # {ranges.get(j, 'unbounded')}"
            for j, v in values.items()
        ]
    return lines
