"""Robot models for the statics: arms, hands and arm + hand assemblies.

``robots.load(name)`` builds an :class:`Assembly`; ``robots.available()`` lists the
names it knows, each a spec file shipped in ``robots/specs/`` (copy one to
describe your own robot, and load it with ``robots.load("my_robot.toml")`` or
:func:`robots.from_spec`; every key is listed in ``docs/spec.md``).
:func:`robots.starter_spec` writes a first spec for any example-robot-data robot
or URDF, and :func:`robots.fingertip_candidates` lists the frames that could be
fingertips. ``robots.register`` adds a name. ``robots.place_object`` puts an
object in the hand from the fingertip positions.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy.typing as npt

from robots.assembly import Assembly
from robots.closing import ClosingStatus, FingerClosing, FingerStatus, HandClosing, close_hand
from robots.fingertips import ContactKind, Fingertip
from robots.fitting import fit_object_sphere, fit_sphere
from robots.placement import Box, ObjectPlacement, PlacedContact, Sphere, place_object
from robots.sources import robot_names
from robots.spec import SPECS_DIR, Spec, build, from_spec, parse_spec
from robots.survey import FingertipCandidate, fingertip_candidates
from robots.template import starter_spec, starter_spec_toml
from statics.exceptions import InvalidValueError, UnknownNameError
from statics.validation import check_instance

#: The built-in assemblies, in the order :func:`available` lists them.
BUILT_IN = ("panda", "allegro", "ur5_allegro", "so101", "z1", "g1_dex3")

_registry: dict[str, Callable[[], Assembly]] = {}


def register(
    name: str, spec_or_builder: str | os.PathLike | Mapping[str, Any] | Callable[[], Assembly]
) -> None:
    """Make :func:`load` know ``name``: a spec (TOML path or mapping), read and checked now
    (:func:`robots.parse_spec`; its models are loaded by :func:`load`), or a function
    building the assembly.

    Raises:
        InvalidValueError: ``name`` is not a non-empty string or is already registered, or
            ``spec_or_builder`` is neither a spec nor a callable.
        SpecError, UnknownNameError: the spec is malformed (:func:`robots.parse_spec`).
    """
    if not isinstance(name, str) or not name or name in _registry:
        raise InvalidValueError("name", name, f"a new, non-empty string (taken: {available()})")
    if callable(spec_or_builder):
        _registry[name] = spec_or_builder
        return
    if not isinstance(spec_or_builder, (str, os.PathLike, Mapping)):
        raise InvalidValueError(
            "spec_or_builder",
            spec_or_builder,
            "a spec (the path of a TOML file, or a mapping) or a function returning an Assembly",
        )
    spec = parse_spec(spec_or_builder)
    _registry[name] = lambda: build(spec, name)


for _name in BUILT_IN:
    register(_name, SPECS_DIR / f"{_name}.toml")


def available() -> tuple[str, ...]:
    """Names that :func:`load` accepts (besides paths of spec files)."""
    return tuple(_registry)


def load(
    name: str | os.PathLike, effort_limits: npt.ArrayLike | Mapping[str, float] | None = None
) -> Assembly:
    """Build the assembly called ``name``, or the one a spec file ``name`` (``*.toml``) describes.

    Loading parses URDFs and meshes (each example-robot-data model once per process).

    Args:
        name: one of :func:`available`, or the path of a TOML spec.
        effort_limits: optional override, as in :meth:`Assembly.with_effort_limits`.

    Raises:
        InvalidValueError: ``name`` is not a string or path, is an example-robot-data
            model without a spec (the message says how to write one), or a registered
            builder returned something else than an Assembly.
        UnknownNameError: ``name`` is neither a known name nor a ``.toml`` path.
        SpecError: the spec file is malformed (see :func:`robots.from_spec`).
    """
    if isinstance(name, os.PathLike):
        name = os.fspath(name)
    allowed = "a robot name (robots.available()) or the path of a .toml spec"
    if not isinstance(name, str) or not name:
        raise InvalidValueError("name", name, allowed)
    if name in _registry:
        assembly = check_instance(
            f"robots.load({name!r})", _registry[name](), Assembly, "an Assembly from its builder"
        )
    elif name.endswith(".toml"):
        assembly = from_spec(name)
    elif name in robot_names() or Path(name).is_file():
        raise InvalidValueError(
            "name",
            name,
            f"{allowed}; {name!r} is a model without a spec: `statics robot init {name} "
            f"> my_robot.toml` writes one (`statics robot describe {name}` shows the model)",
        )
    else:
        raise UnknownNameError("robot (or a path ending in .toml)", name, available())
    if effort_limits is None:
        return assembly
    return assembly.with_effort_limits(effort_limits)


__all__ = [
    "Assembly",
    "Box",
    "ClosingStatus",
    "ContactKind",
    "FingerClosing",
    "FingerStatus",
    "Fingertip",
    "FingertipCandidate",
    "HandClosing",
    "ObjectPlacement",
    "PlacedContact",
    "Spec",
    "Sphere",
    "available",
    "build",
    "close_hand",
    "fingertip_candidates",
    "fit_object_sphere",
    "fit_sphere",
    "from_spec",
    "load",
    "parse_spec",
    "place_object",
    "register",
    "starter_spec",
    "starter_spec_toml",
]
