"""The tables of a robot spec: typed, checked reads, each error naming the spec and the key.

A spec is read from a TOML file (:func:`read_spec`: at most :data:`MAX_SPEC_BYTES`,
UTF-8, a regular file) or taken as a mapping of the same content. Every value is
read through a :class:`Table`, which checks its type and range and raises a
:class:`statics.SpecError` naming the spec, the key (``fingertips[1].xyz``) and
what is allowed.
"""

from __future__ import annotations

import copy
import math
import numbers
import os
import stat
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from statics.exceptions import InvalidValueError, SpecError
from statics.limits import MAX_LENGTH

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

#: Largest spec file read [bytes] (1 MiB): a spec names models and joints, a few KB
#: even for a humanoid with two hands (g1_dex3.toml is 6 KB); tomllib holds the whole
#: text and its tables in memory, so a larger file is refused before it is read.
MAX_SPEC_BYTES = 1 << 20
#: Largest angle of an ``rpy`` [rad]: beyond a full turn the angle was most likely
#: written in degrees.
MAX_ANGLE = 2.0 * math.pi + 1e-9
#: Stands for "no default: the key is required" in :meth:`Table.get`.
REQUIRED: Any = object()


def is_number(value: object) -> bool:
    """True for a real number that is not a bool (TOML integers and floats, numpy reals)."""
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


@dataclass(frozen=True)
class Table:
    """A table of a spec, with where it comes from (for error messages).

    Attributes:
        data: the table's content.
        source: the spec file's path, or ``"<spec mapping>"``.
        key: the table's path in the spec (``""`` for the top table).
    """

    data: Mapping[str, Any]
    source: str
    key: str

    def path(self, key: str) -> str:
        """The full path of ``key`` in this table (``parts[1].xyz``)."""
        return f"{self.key}.{key}" if self.key else key

    def error(self, key: str, problem: str, allowed: str) -> SpecError:
        """A :class:`SpecError` at ``key`` of this table."""
        return SpecError(self.source, self.path(key), problem, allowed)

    def check_keys(self, allowed: Sequence[str]) -> None:
        """Raise :class:`SpecError` at the first key not in ``allowed``."""
        for key in self.data:
            if key not in allowed:
                raise self.error(str(key), "unknown key", ", ".join(allowed))

    def get(self, key: str, kind: type | tuple[type, ...], allowed: str, default: Any = REQUIRED):
        """``data[key]`` checked to be of ``kind``; ``default`` when absent (:data:`REQUIRED`:
        the key must be there)."""
        if key not in self.data:
            if default is REQUIRED:
                raise self.error(key, "missing", allowed)
            return default
        value = self.data[key]
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, kind):
            raise self.error(key, f"{value!r} has the wrong type", allowed)
        return value

    def text(self, key: str, allowed: str, default: Any = REQUIRED) -> str:
        """A string value."""
        return self.get(key, str, allowed, default)

    def number(
        self,
        key: str,
        allowed: str,
        default: float | None = None,
        low: float = -math.inf,
        high: float = math.inf,
    ) -> float:
        """A finite number in ``[low, high]`` (required when ``default`` is None)."""
        if key not in self.data and default is not None:
            return default
        value = self.get(key, numbers.Real, allowed)
        number = float(value)
        if not math.isfinite(number):
            raise self.error(key, f"{value!r} is not finite", allowed)
        if not low <= number <= high:
            raise self.error(key, f"{value!r} is out of range", allowed)
        return number

    def vector(
        self,
        key: str,
        size: int,
        default: Sequence[float] | None = None,
        bound: float = MAX_LENGTH,
        unit: str = "m",
    ) -> np.ndarray:
        """A list of ``size`` finite numbers, each at most ``bound`` in magnitude."""
        allowed = f"a list of {size} finite numbers [{unit}], each at most {bound:g} in magnitude"
        if key not in self.data and default is not None:
            return np.array(default, dtype=float)
        values = self.get(key, (list, tuple, np.ndarray), allowed)
        if len(values) != size or not all(is_number(v) for v in values):
            raise self.error(key, f"{list(values)!r}", allowed)
        vector = np.array(values, dtype=float)
        if not np.all(np.isfinite(vector)):
            raise self.error(key, f"{list(values)!r} is not finite", allowed)
        if np.any(np.abs(vector) > bound):
            raise self.error(key, f"{list(values)!r} is out of range", allowed)
        return vector

    def strings(self, key: str, allowed: str, default: list[str] | None = None) -> list[str]:
        """A list of strings (required when ``default`` is None)."""
        values = self.get(key, (list, tuple), allowed, REQUIRED if default is None else default)
        if not all(isinstance(v, str) for v in values):
            raise self.error(key, f"{list(values)!r}", allowed)
        return list(values)

    def table(self, key: str, default: Mapping | None = None) -> Table:
        """A sub-table (required when ``default`` is None)."""
        data = self.get(key, Mapping, "a table", REQUIRED if default is None else default)
        return Table(data, self.source, self.path(key))

    def tables(self, key: str, allowed: str, required: bool = True) -> list[Table]:
        """An array of tables (``[[key]]``): at least one when ``required``, else possibly
        empty or absent."""
        if key not in self.data and not required:
            return []
        items = self.get(key, (list, tuple), allowed)
        if (required and not items) or not all(isinstance(item, Mapping) for item in items):
            raise self.error(key, f"{items!r}", allowed)
        return [Table(item, self.source, f"{self.path(key)}[{i}]") for i, item in enumerate(items)]

    def values(self, allowed: str, low: float = -math.inf, high: float = math.inf) -> dict:
        """Every entry of this table as ``{key: finite number in [low, high]}``."""
        for key in self.data:
            if not isinstance(key, str):
                raise self.error(repr(key), "a key that is not a string", "joint names")
        return {key: self.number(key, allowed, low=low, high=high) for key in self.data}


def read_spec(spec: object) -> tuple[Table, Path]:
    """The top table of a spec file (TOML) or mapping, and the folder its paths are relative to
    (the file's folder; the current folder for a mapping).

    Raises:
        InvalidValueError: ``spec`` is neither a path (str or os.PathLike) nor a mapping.
        SpecError: the file does not exist, is not a regular file, is larger than
            :data:`MAX_SPEC_BYTES`, cannot be read, is not UTF-8 or not valid TOML.
    """
    if isinstance(spec, Mapping):  # a copy: what the caller changes later changes nothing
        return Table(copy.deepcopy(dict(spec)), "<spec mapping>", ""), Path.cwd()
    if not isinstance(spec, (str, os.PathLike)) or not os.fspath(spec):
        raise InvalidValueError(
            "spec", spec, "the path of a TOML robot spec (str or os.PathLike) or a mapping"
        )
    path = Path(os.fspath(spec))
    text = read_text(path, "the path of a TOML robot spec")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise SpecError(str(path), "", f"not valid TOML ({error})", "a TOML file") from None
    return Table(data, str(path), ""), path.parent


def read_text(path: Path, what: str) -> str:
    """The UTF-8 text of a regular file of at most :data:`MAX_SPEC_BYTES`, checked before
    it is opened (a FIFO or a device is never opened)."""
    try:
        info = path.stat()
    except FileNotFoundError:
        raise SpecError(str(path), "", "no such file", what) from None
    except OSError as error:
        raise SpecError(str(path), "", f"cannot be read ({error.strerror})", what) from None
    if not stat.S_ISREG(info.st_mode):
        raise SpecError(str(path), "", "not a regular file (a directory, FIFO or device)", what)
    limit = f"a file of at most {MAX_SPEC_BYTES} bytes"
    if info.st_size > MAX_SPEC_BYTES:
        raise SpecError(str(path), "", f"{info.st_size} bytes is too large", limit)
    try:
        with path.open("rb") as stream:
            raw = stream.read(MAX_SPEC_BYTES + 1)
    except OSError as error:
        raise SpecError(str(path), "", f"cannot be read ({error.strerror})", what) from None
    if len(raw) > MAX_SPEC_BYTES:
        raise SpecError(str(path), "", "grew beyond the limit while read", limit)
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as error:
        raise SpecError(
            str(path),
            "",
            f"not UTF-8 text (byte 0x{raw[error.start]:02x} at offset {error.start})",
            "a UTF-8 TOML file (TOML is UTF-8; re-save it as UTF-8)",
        ) from None
