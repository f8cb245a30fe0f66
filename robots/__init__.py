"""Robot models for the statics: arms, hands and arm + hand assemblies.

``robots.load(name)`` builds an :class:`Assembly` from example-robot-data;
``robots.available()`` lists the names it knows, each a spec file shipped in
``robots/specs/`` (copy one to describe your own robot, and load it with
``robots.load("my_robot.toml")`` or :func:`robots.from_spec`).
``robots.register`` adds a name. ``robots.place_object`` puts an object in the
hand from the fingertip positions.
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
from robots.spec import SPECS_DIR, from_spec
from statics.exceptions import InvalidValueError, UnknownNameError

#: The built-in assemblies, in the order :func:`available` lists them.
BUILT_IN = ("panda", "allegro", "ur5_allegro", "so101", "z1", "g1_dex3")

_registry: dict[str, Callable[[], Assembly]] = {}


def register(
    name: str, spec_or_builder: str | Path | Mapping[str, Any] | Callable[[], Assembly]
) -> None:
    """Make :func:`load` know ``name``: a spec (TOML path or mapping) or a function building it.

    Raises:
        InvalidValueError: ``name`` is empty or already registered.
    """
    if not name or name in _registry:
        raise InvalidValueError("name", name, f"a new, non-empty name (taken: {available()})")
    if callable(spec_or_builder):
        _registry[name] = spec_or_builder
    else:
        spec = spec_or_builder
        _registry[name] = lambda: from_spec(spec, name=name)


for _name in BUILT_IN:
    register(_name, SPECS_DIR / f"{_name}.toml")


def available() -> tuple[str, ...]:
    """Names that :func:`load` accepts (besides paths of spec files)."""
    return tuple(_registry)


def load(
    name: str | Path, effort_limits: npt.ArrayLike | Mapping[str, float] | None = None
) -> Assembly:
    """Build the assembly called ``name``, or the one a spec file ``name`` (``*.toml``) describes.

    Loading parses URDFs and meshes: about a second (more for a humanoid).

    Args:
        name: one of :func:`available`, or the path of a TOML spec.
        effort_limits: optional override, as in :meth:`Assembly.with_effort_limits`.

    Raises:
        UnknownNameError: ``name`` is neither a known name nor a ``.toml`` path.
        SpecError: the spec file is malformed (see :func:`robots.from_spec`).
    """
    if isinstance(name, os.PathLike):
        name = os.fspath(name)
    if not isinstance(name, str):
        raise UnknownNameError("robot (or a path ending in .toml)", repr(name), available())
    if name in _registry:
        assembly = _registry[name]()
    elif name.endswith(".toml"):
        assembly = from_spec(name)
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
    "HandClosing",
    "ObjectPlacement",
    "PlacedContact",
    "Sphere",
    "available",
    "close_hand",
    "fit_object_sphere",
    "fit_sphere",
    "from_spec",
    "load",
    "place_object",
    "register",
]
