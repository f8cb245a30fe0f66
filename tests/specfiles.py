"""Helpers of the spec tests: the built-in specs as mappings, a TOML writer, small URDFs."""

from __future__ import annotations

import copy
import sys
from pathlib import Path

from robots.spec import SPECS_DIR

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

EXAMPLES = SPECS_DIR / "examples"

#: A two-link URDF: a fixed base with a collision sphere, one revolute joint limited to
#: [0.5, 1.0] rad (neutral 0 lies outside), a tip link with a 10 mm collision sphere.
SMALL_URDF = """<?xml version="1.0"?>
<robot name="small">
  <link name="base">
    <collision><geometry><sphere radius="0.05"/></geometry></collision>
  </link>
  <link name="tip">
    <inertial><mass value="0.2"/><origin xyz="0 0 0.1"/>
      <inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 0.2"/><geometry><sphere radius="0.01"/></geometry></collision>
  </link>
  <joint name="hinge" type="revolute">
    <parent link="base"/><child link="tip"/><origin xyz="0 0 0.1"/><axis xyz="0 1 0"/>
    <limit effort="3" lower="0.5" upper="1.0" velocity="1"/>
  </joint>
</robot>
"""


def spec_of(name: str) -> dict:
    """A built-in spec (or an example's, ``examples/NAME``) as a fresh mapping."""
    return copy.deepcopy(tomllib.loads((SPECS_DIR / f"{name}.toml").read_text()))


def to_toml(value: dict, prefix: str = "") -> str:
    """Enough of a TOML writer for the specs: tables, arrays of tables, scalars and lists."""
    scalars, tables = [], []
    for key, item in value.items():
        if isinstance(item, dict):
            tables.append(f"\n[{prefix}{key}]\n" + to_toml(item, f"{prefix}{key}."))
        elif isinstance(item, list) and item and isinstance(item[0], dict):
            tables += [
                f"\n[[{prefix}{key}]]\n" + to_toml(entry, f"{prefix}{key}.") for entry in item
            ]
        else:
            scalars.append(f'"{key}" = {toml_value(item)}')
    return "\n".join(scalars) + "".join(tables) + "\n"


def toml_value(item: object) -> str:
    if isinstance(item, str):
        return f'"{item}"'
    if isinstance(item, bool):
        return str(item).lower()
    if isinstance(item, list):
        return "[" + ", ".join(toml_value(v) for v in item) + "]"
    if isinstance(item, dict):
        return "{" + ", ".join(f'"{k}" = {toml_value(v)}' for k, v in item.items()) + "}"
    return repr(item)


def write(path: Path, spec: dict) -> Path:
    """``spec`` written as TOML to ``path``."""
    path.write_text(to_toml(spec))
    return path
