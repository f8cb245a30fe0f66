"""Where a model comes from: an example-robot-data name or a URDF file, parsed by Pinocchio.

:func:`load_models` turns a source into :class:`Models` (the kinematic model and its
collision and visual geometry). A URDF is checked before Pinocchio reads it: a
regular file of at most :data:`MAX_URDF_BYTES`, well-formed XML whose root is
``<robot>`` with at least one ``<link>``, each joint between two of them; a mesh
that Pinocchio cannot find or read is a :class:`statics.FileFormatError` naming the
URDF, the line of the mesh and the mesh. Relative mesh paths are looked up in the
``package_dirs`` given, then in the URDF's own folder.

example-robot-data models are package data that never change while a process
runs: each is parsed once per process and handed out as a fresh copy
(:meth:`Models.copy`), so that mounting one robot several times, or loading the
same robot again, costs a copy instead of parsing its URDF and meshes again.
"""

from __future__ import annotations

import functools
import os
import re
import xml.etree.ElementTree as ElementTree
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import example_robot_data
import pinocchio as pin

from statics.exceptions import FileFormatError, InvalidValueError, PathError, UnknownNameError
from statics.validation import input_file

#: Largest URDF file read [bytes] (16 MiB): the largest URDF of example-robot-data
#: (tiago_dual) is 0.2 MB; Pinocchio's parser holds the whole document in memory.
MAX_URDF_BYTES = 16 << 20
#: How many parsed example-robot-data models a process keeps (each with its meshes).
CACHED_ROBOTS = 8


@dataclass(frozen=True, eq=False)
class Models:
    """A kinematic model with its collision and visual geometry (plain Pinocchio objects).

    Attributes:
        model: the kinematic and inertial model.
        collision: collision geometry (coal shapes and meshes).
        visual: visual geometry (meshes).
    """

    model: pin.Model
    collision: pin.GeometryModel
    visual: pin.GeometryModel

    def copy(self) -> Models:
        """A copy whose model and geometry models (names, placements) are independent of
        this one's; the coal shapes, which nothing changes, are shared."""
        return Models(pin.Model(self.model), self.collision.copy(), self.visual.copy())


def robot_names() -> tuple[str, ...]:
    """The names example-robot-data loads, sorted."""
    return tuple(sorted(example_robot_data.robots_loader.ROBOTS))


def load_robot(name: str) -> Models:
    """A fresh copy of the example-robot-data robot ``name``.

    Raises:
        UnknownNameError: not an example-robot-data name (close matches listed).
        InvalidValueError: example-robot-data cannot load it here (a missing dependency).
    """
    if name not in example_robot_data.robots_loader.ROBOTS:
        raise UnknownNameError("example-robot-data robot", name, robot_names())
    return _parsed_robot(name).copy()


@functools.lru_cache(maxsize=CACHED_ROBOTS)
def _parsed_robot(name: str) -> Models:
    # Kept per process, handed out as copies. Measured on the 2-core machine: a second
    # so101 5.7 s -> 13 us; trifinger.toml, one finger_edu parsed for three parts,
    # 0.3 s -> 8 ms.
    try:
        robot = example_robot_data.load(name)
    except (ImportError, OSError, RuntimeError, ValueError) as error:  # its loader's own
        message = " ".join(str(error).split())
        raise InvalidValueError(
            "robot", name, f"a robot example-robot-data loads here ({message})"
        ) from None
    return Models(robot.model, robot.collision_model, robot.visual_model)


def check_urdf(path: Path) -> ElementTree.Element:
    """The root element of the URDF at ``path``, checked before Pinocchio reads it.

    Raises:
        PathError: missing, not a regular file (a directory, FIFO or device), unreadable.
        FileFormatError: larger than :data:`MAX_URDF_BYTES`, not well-formed XML, a root
            element other than ``<robot>``, no ``<link>``, or a joint whose parent or
            child is not a link.
    """
    input_file("urdf", path)
    size = path.stat().st_size
    if size > MAX_URDF_BYTES:
        raise FileFormatError(str(path), 0, f"{size} bytes; at most {MAX_URDF_BYTES} allowed")
    try:
        root = ElementTree.fromstring(path.read_bytes())
    except ElementTree.ParseError as error:
        line = error.position[0]
        raise FileFormatError(
            str(path), line, f"not a URDF: not well-formed XML ({error})"
        ) from None
    except OSError as error:
        raise PathError("urdf", path, f"cannot be read ({error.strerror})") from None
    if root.tag != "robot":
        raise FileFormatError(
            str(path), 1, f"not a URDF: the root element is <{root.tag}>, not <robot>"
        )
    if root.find("link") is None:
        raise FileFormatError(str(path), 1, "not a URDF: no <link> element")
    check_joint_links(path, root)
    return root


def check_joint_links(path: Path, root: ElementTree.Element) -> None:
    """Every ``<joint>``'s parent and child name a ``<link>`` (urdfdom would otherwise print
    its own error lines before refusing the file)."""
    links = {link.get("name") for link in root.findall("link")}
    for joint in root.findall("joint"):
        for end in ("parent", "child"):
            element = joint.find(end)
            link = None if element is None else element.get("link")
            if link not in links:
                name = joint.get("name", "")
                line = line_of(path.read_text(errors="replace"), f'"{name}"')
                raise FileFormatError(
                    str(path), line, f"joint {name!r}: its {end} link {link!r} is not a <link>"
                )


def load_urdf(path: str | os.PathLike, package_dirs: Sequence[str | os.PathLike] = ()) -> Models:
    """The models of a URDF file (see the module docstring for the checks).

    Args:
        path: the URDF file.
        package_dirs: folders where ``package://`` and relative mesh paths are looked up,
            before the URDF's own folder.

    Raises:
        PathError: the file or a package folder is missing or unreadable.
        FileFormatError: the URDF does not parse, or a mesh it names is missing or unreadable.
    """
    urdf = Path(os.fspath(path))
    check_urdf(urdf)
    folders = [str(Path(os.fspath(d))) for d in package_dirs]
    for folder in folders:
        if not Path(folder).is_dir():
            raise PathError("package_dirs", folder, "not a folder")
    folders.append(str(urdf.resolve().parent))
    try:
        model, collision, visual = pin.buildModelsFromUrdf(str(urdf), folders)
    except (ValueError, RuntimeError) as error:
        raise urdf_error(urdf, str(error)) from None
    return Models(model, collision, visual)


def urdf_error(urdf: Path, message: str) -> FileFormatError:
    """Pinocchio's failure to read ``urdf`` as one line, at the line of the mesh it names."""
    missing = re.search(r"Mesh (.+?) could not be found", message)
    unreadable = re.search(r"Could not load resource (\S+)\s*\n?(.*)", message)
    text = urdf.read_text(errors="replace")
    if missing:
        mesh = missing.group(1)
        return FileFormatError(str(urdf), line_of(text, mesh), f"mesh {mesh!r} not found")
    if unreadable:
        mesh, reason = unreadable.group(1), unreadable.group(2).strip() or "unreadable"
        return FileFormatError(
            str(urdf), line_of(text, Path(mesh).name), f"mesh {mesh!r} cannot be read ({reason})"
        )
    first = next((line.strip() for line in message.splitlines() if line.strip()), message)
    return FileFormatError(str(urdf), 1, f"Pinocchio cannot read it: {first}")


def line_of(text: str, needle: str) -> int:
    """The 1-based line of the first occurrence of ``needle`` in ``text`` (1 if absent)."""
    at = text.find(needle)
    return 1 if at < 0 else text.count("\n", 0, at) + 1


def load_models(source: str | os.PathLike) -> Models:
    """The models of an example-robot-data name or of a URDF path.

    Raises:
        UnknownNameError: neither an example-robot-data name nor an existing file
            (example-robot-data's close matches listed).
        InvalidValueError: ``source`` is not a non-empty string or path.
        PathError, FileFormatError: as :func:`load_urdf`.
    """
    if not isinstance(source, (str, os.PathLike)) or not os.fspath(source):
        raise InvalidValueError(
            "source", source, "an example-robot-data name or the path of a URDF file"
        )
    text = str(os.fspath(source))
    if text in example_robot_data.robots_loader.ROBOTS:
        return load_robot(text)
    if not Path(text).exists():
        raise UnknownNameError(
            "example-robot-data robot (or the path of a URDF file)", str(text), robot_names()
        )
    return load_urdf(text)
