"""Validation of user input at the bottom of every layer, and immutable pose fields.

``as_array``, ``as_real``, ``as_int``, ``as_flag`` and ``as_se3`` turn user values
into checked arrays, numbers, flags and poses (``as_real_array`` checks the type and
shape of a batch without reading it, for a memory-mapped one); ``check_instance``
checks the type of an object argument; ``input_file`` and ``output_path`` check files
before any work starts, and ``atomic_output`` (a stream) and ``write_atomic`` (bytes
or text) write an output so that a failure, or a kill, leaves no half-written file
(typed errors from :mod:`statics.exceptions` otherwise). The resource limits are in
:mod:`statics.limits`; ``check_sweep_size`` and ``as_timeout`` apply some of them.
:class:`PoseField` stores a dataclass's pose as read-only rotation and translation arrays and
hands out a fresh ``pin.SE3`` on every read, so that no caller can change a
frozen value (or a cache built from it) by mutating a pose. Dataclasses with
pose fields are declared with :func:`frozen_dataclass`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import numbers
import os
import sys
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO, Any, Literal, TypeVar, overload

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from statics.exceptions import (
    InvalidRotationError,
    InvalidValueError,
    NonFiniteError,
    PathError,
    ResourceLimitError,
    ShapeError,
    describe,
)
from statics.limits import (
    MAX_SCHEDULER_TIMEOUT,
    MAX_SWEEP_BYTES,
    sweep_bytes,
)

if sys.version_info >= (3, 11):
    from typing import dataclass_transform
else:
    from typing_extensions import dataclass_transform

_T = TypeVar("_T")

#: Largest accepted ``max|R^T R - I|`` for a user rotation.
ROTATION_TOLERANCE = 1e-8
_EYE3 = np.eye(3)


def _default_file_mode() -> int:
    mask = os.umask(0o022)  # read the umask once, at import (os.umask also sets it)
    os.umask(mask)
    return 0o666 & ~mask


#: Permissions of a new output file, as ``open`` would give it.
_FILE_MODE = _default_file_mode()


def as_array(
    name: str,
    value: npt.ArrayLike,
    shape: tuple[int | None, ...],
    bound: float | None = None,
    allowed: str = "",
) -> np.ndarray:
    """Return ``value`` as a finite float array of the given shape (None: any size),
    every entry at most ``bound`` in magnitude if one is given (``allowed`` says so in
    the error).

    Raises:
        ShapeError: the shape differs.
        NonFiniteError: an entry is NaN or infinite.
        InvalidValueError: an entry beyond ``bound``.
    """
    array = as_float_array(name, value)
    if array.shape != shape and (
        array.ndim != len(shape)
        or any(want is not None and got != want for got, want in zip(array.shape, shape))
    ):
        expected = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
        raise ShapeError(name, array.shape, expected)
    # One pass: |x| <= bound fails for NaN and inf too; the reason is found only then.
    within = np.isfinite(array) if bound is None else np.abs(array) <= bound
    if not within.all():
        if not np.isfinite(array).all():
            raise NonFiniteError(name, array)
        raise InvalidValueError(name, array, allowed or f"entries of at most {bound:g}")
    return array


def _rotation_error(R: np.ndarray) -> tuple[float, float]:
    """``max|R^T R - I|`` and ``det R`` of one 3 x 3 matrix, in closed form (NaN for NaN/inf)."""
    (a, b, c), (d, e, f), (g, h, i) = R.tolist()
    error = max(
        abs(a * a + d * d + g * g - 1.0),
        abs(b * b + e * e + h * h - 1.0),
        abs(c * c + f * f + i * i - 1.0),
        abs(a * b + d * e + g * h),
        abs(a * c + d * f + g * i),
        abs(b * c + e * f + h * i),
    )
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    return error, det


def as_float_array(name: str, value: object) -> np.ndarray:
    """``value`` as a float array; real numbers only (no strings, None, complex, ragged)."""
    if isinstance(value, (str, bytes)) or value is None:
        raise InvalidValueError(name, value, "an array of real numbers")
    try:
        raw = np.asarray(value)
    except ValueError:  # numpy's message for ragged nested sequences
        raise InvalidValueError(name, value, "a rectangular array (rows of equal length)") from None
    if raw.dtype.kind not in "biuf":
        kind = "complex" if raw.dtype.kind == "c" else f"dtype {raw.dtype}"
        raise InvalidValueError(
            name, value, f"an array of real numbers, not {kind} (no strings, None or complex)"
        )
    return raw.astype(float, copy=False)


def as_real_array(name: str, value: object, shape: tuple[int | None, ...]) -> np.ndarray:
    """``value`` as an array of real numbers (integers or floats, not booleans) of the
    given shape (None: any size), its entries not yet read: an ndarray (a memory-mapped
    one too) is returned as it is, other values converted as :func:`as_float_array` does.
    Check the entries with :func:`as_array`, part by part.

    Raises:
        InvalidValueError: strings, None, complex, booleans, objects, ragged rows.
        ShapeError: the shape differs.
    """
    array = value if isinstance(value, np.ndarray) else as_float_array(name, value)
    if array.dtype.kind not in "iuf":
        raise InvalidValueError(
            name, value, f"an array of real numbers, not dtype {array.dtype} (no booleans)"
        )
    if array.ndim != len(shape) or any(
        want is not None and got != want for got, want in zip(array.shape, shape)
    ):
        expected = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
        raise ShapeError(name, array.shape, expected)
    return array


def as_real(name: str, value: object, allowed: str = "a finite real number") -> float:
    """``value`` as a finite float: a real number (not a bool, string, None, list or complex).

    Raises:
        InvalidValueError: not a real scalar, or NaN or infinite (``allowed`` says what is).
    """
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value[()]
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise InvalidValueError(name, value, allowed)
    number = float(value)
    if not np.isfinite(number):
        raise InvalidValueError(name, value, allowed)
    return number


def as_int(name: str, value: object, low: int, high: int | None = None) -> int:
    """``value`` as a Python int in ``[low, high]`` (an int or numpy integer, not a bool).

    Raises:
        InvalidValueError: not an integer, or out of the range.
    """
    allowed = f"an integer >= {low}" if high is None else f"an integer in [{low}, {high}]"
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise InvalidValueError(name, value, allowed)
    number = int(value)  # exact for numpy's unsigned 64-bit integers too
    if number < low or (high is not None and number > high):
        raise InvalidValueError(name, value, allowed)
    return number


def as_flag(name: str, value: object) -> bool:
    """``value`` as a bool: True or False (or a numpy bool), nothing else.

    Raises:
        InvalidValueError: any other value (``"no"``, 0, None...).
    """
    if not isinstance(value, (bool, np.bool_)):
        raise InvalidValueError(name, value, "True or False")
    return bool(value)


def as_timeout(name: str, value: object) -> float:
    """``value`` as a time-out [s]: a real number in ``(0, MAX_SCHEDULER_TIMEOUT]``.

    Raises:
        InvalidValueError: otherwise.
    """
    allowed = f"a time-out in seconds, > 0 and at most {MAX_SCHEDULER_TIMEOUT:g}"
    seconds = as_real(name, value, allowed)
    if not 0.0 < seconds <= MAX_SCHEDULER_TIMEOUT:
        raise InvalidValueError(name, value, allowed)
    return seconds


def check_sweep_size(
    name: str,
    configurations: int,
    nq: int,
    nv: int,
    contacts: int,
    dim: int,
    chunk_size: int,
    replace_each: bool = False,
) -> None:
    """Refuse a sweep whose memory (:func:`statics.limits.sweep_bytes`) would exceed
    :data:`~statics.limits.MAX_SWEEP_BYTES`, before any work.

    Raises:
        ResourceLimitError: too many configurations; the message gives the most allowed.
    """
    sizes = (nq, nv, contacts, dim, chunk_size, replace_each)
    need = sweep_bytes(configurations, *sizes)
    if need <= MAX_SWEEP_BYTES:
        return
    low, high = 1, int(configurations)  # the most configurations within the limit
    while low < high:
        middle = (low + high + 1) // 2
        low, high = (
            (middle, high) if sweep_bytes(middle, *sizes) <= MAX_SWEEP_BYTES else (low, middle - 1)
        )
    raise ResourceLimitError(
        name,
        configurations,
        f"at most {low} configurations of this robot in one sweep (they would need "
        f"{need / 2**30:.1f} GiB, the limit is {MAX_SWEEP_BYTES / 2**30:.0f} GiB); "
        "sweep them in parts",
    )


def check_instance(name: str, value: object, kind: type | tuple[type, ...], what: str) -> Any:
    """``value`` if it is an instance of ``kind``; else :class:`InvalidValueError` (``what``)."""
    if not isinstance(value, kind):
        raise InvalidValueError(name, value, what)
    return value


def _path(name: str, path: object) -> Path:
    if not isinstance(path, (str, os.PathLike)):  # shown by a short description
        raise PathError(name, describe(path), "expected a file path (str or os.PathLike)")
    if not str(path):
        raise PathError(name, path, "expected a file path (str or os.PathLike)")
    try:
        checked = Path(path)
    except TypeError:  # a PathLike of bytes
        raise PathError(name, path, "expected a file path (str or os.PathLike)") from None
    if "\0" in str(checked):
        raise PathError(name, checked, "a path holds no NUL character")
    return checked


@contextlib.contextmanager
def _os_errors(name: str, path: Path) -> Iterator[None]:
    """OSError of a check (a name too long, a loop of links...) as a PathError."""
    try:
        yield
    except OSError as error:
        raise PathError(name, path, f"cannot use it ({error.strerror or error})") from None


def input_file(name: str, path: object, max_bytes: int | None = None) -> Path:
    """An existing, regular, readable file (a symlink is followed to its target), of at
    most ``max_bytes`` bytes if given. Nothing is opened: a pipe is refused, not read.

    Raises:
        PathError: missing, a directory, a device or a pipe, or not readable.
        ResourceLimitError: larger than ``max_bytes``.
    """
    path = _path(name, path)
    with _os_errors(name, path):
        return _input_file(name, path, max_bytes)


def _input_file(name: str, path: Path, max_bytes: int | None) -> Path:
    if not path.exists():
        raise PathError(name, path, "no such file")
    if not path.is_file():
        raise PathError(name, path, "not a regular file (a directory, device or pipe)")
    if not os.access(path, os.R_OK):
        raise PathError(name, path, "not readable (permission denied)")
    if max_bytes is not None:
        size = path.stat().st_size
        if size > max_bytes:
            raise ResourceLimitError(
                f"{name} {str(path)!r}",
                f"{size} bytes",
                f"a file of at most {max_bytes} bytes ({max_bytes / 2**30:.3g} GiB); split it",
            )
    return path


def output_path(name: str, path: object) -> Path:
    """A path an output can be written to, checked before the work starts.

    The folder must exist and be writable; the path must not be a directory or a
    device (``/dev/full``): outputs are regular files, replaced atomically by
    :func:`write_atomic`. ``os.devnull`` is accepted (the output is discarded).

    Raises:
        PathError: otherwise.
    """
    path = _path(name, path)
    if os.path.abspath(path) == os.devnull:
        return path
    with _os_errors(name, path):
        return _output_path(name, path)


def _output_path(name: str, path: Path) -> Path:
    folder = path.parent
    if path.is_dir():
        raise PathError(name, path, "is a directory; give a file name")
    if path.exists() and not path.is_file():
        raise PathError(name, path, "not a regular file (a device or a pipe); give a file name")
    if not folder.is_dir():
        raise PathError(name, path, f"folder {str(folder)!r} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise PathError(name, path, f"folder {str(folder)!r} is not writable")
    return path


@overload
def atomic_output(
    name: str, path: object, mode: Literal["w"]
) -> contextlib.AbstractContextManager[IO[str]]: ...
@overload
def atomic_output(
    name: str, path: object, mode: Literal["wb"]
) -> contextlib.AbstractContextManager[IO[bytes]]: ...
def atomic_output(
    name: str, path: object, mode: str = "w"
) -> contextlib.AbstractContextManager[Any]:
    """A stream (text, UTF-8, ``newline=""``, with ``mode="w"``; bytes with ``"wb"``) on
    a temporary file in the folder of ``path``, renamed onto ``path`` when the ``with``
    block ends; if the block raises, the temporary file is removed and ``path`` is left
    as it was. Until the rename ``path`` is untouched, so a process killed at any moment
    leaves either the old file (or none) or the whole new one (and, killed before the
    rename, its hidden temporary file ``.NAME.*.tmp`` beside it). The new file keeps the
    permissions of the one it replaces (else those ``open`` would give). ``os.devnull``
    discards what is written.

    Raises:
        PathError: the path is not writable (:func:`output_path`), or a write failed
            (disk full, permission): the message names the path and the reason.
    """
    if mode not in ("w", "wb"):
        raise InvalidValueError("mode", mode, "'w' (text) or 'wb' (bytes)")
    return _atomic_output(name, output_path(name, path), mode)


def _open(descriptor: int | str, mode: str) -> IO[Any]:
    """A text stream (UTF-8, ``newline=""``) for ``"w"``, a byte stream for ``"wb"``."""
    if mode == "w":
        return open(descriptor, "w", encoding="utf-8", newline="")
    return open(descriptor, "wb")


@contextlib.contextmanager
def _atomic_output(name: str, path: Path, mode: str) -> Iterator[IO[Any]]:
    if os.path.abspath(path) == os.devnull:
        with _open(os.devnull, mode) as sink:  # discarded; never replace the device
            yield sink
        return
    try:
        descriptor, temporary = tempfile.mkstemp(
            dir=path.parent, prefix=f".{path.name[:200]}.", suffix=".tmp"
        )
    except OSError as error:
        raise PathError(name, path, f"cannot write it ({error.strerror or error})") from None
    try:
        with _open(descriptor, mode) as stream:
            yield stream
            stream.flush()
            os.fsync(stream.fileno())
        os.chmod(temporary, path.stat().st_mode & 0o777 if path.exists() else _FILE_MODE)
        os.replace(temporary, path)
    except OSError as error:
        Path(temporary).unlink(missing_ok=True)
        raise PathError(name, path, f"cannot write it ({error.strerror or error})") from None
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def write_atomic(name: str, path: object, data: str | bytes) -> Path:
    """Write ``data`` to a temporary file in the same folder, then rename it onto ``path``
    (:func:`atomic_output`, the one mechanism of every output).

    A failure (disk full, permission) leaves ``path`` as it was and no temporary file.

    Raises:
        PathError: the path is not writable (:func:`output_path`) or the write failed.
    """
    target = output_path(name, path)
    payload = data.encode() if isinstance(data, str) else data
    with atomic_output(name, target, "wb") as stream:
        stream.write(payload)
    return target


#: Slack [rad or m] beyond a joint limit still counted as inside it (round-off of q).
JOINT_LIMIT_TOLERANCE = 1e-9


def check_robot(name: str, robot: object, fingerprint: bytes | None = None) -> pin.Model:
    """The ``pin.Model`` of a robot argument (anything with a ``model`` attribute holding
    one); with ``fingerprint``, the model must also have it (:func:`model_fingerprint`).

    Raises:
        InvalidValueError: ``robot`` is None or has no Pinocchio model, or another model
            than the fingerprint's.
    """
    model = getattr(robot, "model", None)
    if not isinstance(model, pin.Model):
        raise InvalidValueError(name, robot, "a robot with a pinocchio model (robots.load(name))")
    if fingerprint is not None and model_fingerprint(model) != fingerprint:
        raise InvalidValueError(
            name,
            robot,
            "the robot this work was given (the same joints, frames, placements, inertias "
            "and limits); this is another one",
        )
    return model


def model_fingerprint(model: pin.Model) -> bytes:
    """A digest of what a model computes with: its joints (names, placements), inertias,
    frames (names, parents, placements), position limits and gravity, rounded to 9
    significant digits (so that one URDF read on two machines gives one fingerprint)."""
    digest = hashlib.sha256()
    digest.update(
        repr((model.nq, model.nv, list(model.names), [f.name for f in model.frames])).encode()
    )
    numbers = [
        *(p.homogeneous for p in model.jointPlacements),
        *(np.r_[i.mass, i.lever, i.inertia.ravel()] for i in model.inertias),
        *(np.r_[f.parentJoint, f.placement.homogeneous.ravel()] for f in model.frames),
        np.asarray(model.lowerPositionLimit),
        np.asarray(model.upperPositionLimit),
        np.asarray(model.gravity.vector),
    ]
    for values in numbers:
        rounded = np.array([float(f"{v:.9g}") for v in np.ravel(values)])
        digest.update(rounded.tobytes())
    return digest.digest()


def check_joint_limits(name: str, model: pin.Model, q: np.ndarray) -> None:
    """Raise unless every coordinate of ``q`` (nq,) is within the model's position limits.

    Raises:
        InvalidValueError: the first coordinate outside its limits (by more than
            :data:`JOINT_LIMIT_TOLERANCE`), with its joint and the limits.
    """
    lower, upper = np.asarray(model.lowerPositionLimit), np.asarray(model.upperPositionLimit)
    outside = (q < lower - JOINT_LIMIT_TOLERANCE) | (q > upper + JOINT_LIMIT_TOLERANCE)
    if not outside.any():
        return
    i = int(np.flatnonzero(outside)[0])
    joint = next(
        model.names[j]
        for j in range(1, model.njoints)
        if model.idx_qs[j] <= i < model.idx_qs[j] + model.nqs[j]
    )
    raise InvalidValueError(
        f"{name}[{i}] (joint {joint!r})",
        float(q[i]),
        f"within its limits [{lower[i]:.6g}, {upper[i]:.6g}] "
        f"({int(outside.sum())} coordinates are outside); pass allow_outside_limits=True "
        "to compute at such a configuration anyway",
    )


def check_rotations(name: str, R: npt.ArrayLike, tol: float = ROTATION_TOLERANCE) -> np.ndarray:
    """Check one rotation ``(3, 3)`` or a stack ``(N, 3, 3)``: finite, orthonormal, det +1.

    One rotation is checked in closed form (a few microseconds), a stack with numpy.

    Raises:
        NonFiniteError: NaN or inf entries.
        InvalidRotationError: ``max|R^T R - I| > tol`` or ``det R < 0``.
    """
    R = as_float_array(name, R)
    if R.shape == (3, 3):
        error, det = _rotation_error(R)
        if error <= tol and det > 0.0:  # False for NaN: checked below
            return R
    if R.shape[-2:] != (3, 3) or R.ndim not in (2, 3):
        raise ShapeError(name, R.shape, "(3, 3) or (N, 3, 3)")
    if not np.isfinite(R).all():
        raise NonFiniteError(name, R)
    errors = np.abs(np.swapaxes(R, -1, -2) @ R - _EYE3).max(axis=(-2, -1))
    bad = (errors > tol) | (np.linalg.det(R) < 0.0)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        label = name if R.ndim == 2 else f"{name}[{i}]"
        raise InvalidRotationError(label, R.reshape(-1, 3, 3)[i], np.ravel(errors)[i], tol)
    return R


@dataclasses.dataclass(frozen=True, eq=False)
class ValidPose:
    """A pose known to be valid: computed by Pinocchio from validated poses.

    A :class:`PoseField` stores it without checking it again (rounding in
    products of valid poses stays far below :data:`ROTATION_TOLERANCE`).
    Only for poses that never came from a user; :func:`valid_pose` makes one.
    """

    rotation: np.ndarray
    translation: np.ndarray


def valid_pose(pose: pin.SE3) -> ValidPose:
    """Mark a pose computed from validated ones (e.g. ``wMf * fMc``) as valid."""
    return ValidPose(pose.rotation, pose.translation)


def as_se3(name: str, pose: pin.SE3 | npt.ArrayLike) -> pin.SE3:
    """Validate a user pose (``pin.SE3`` or 4x4 homogeneous matrix) and return a copy."""
    if isinstance(pose, pin.SE3):
        R, p = pose.rotation, pose.translation
    else:
        H = as_array(name, pose, (4, 4))
        if not np.allclose(H[3], [0.0, 0.0, 0.0, 1.0]):
            raise ShapeError(name, H.shape, "a homogeneous matrix with last row [0, 0, 0, 1]")
        R, p = H[:3, :3], H[:3, 3]
    check_rotations(f"{name}.rotation", R)
    p = as_array(f"{name}.translation", p, (3,))
    return pin.SE3(np.array(R), np.array(p))


def read_only(value: npt.ArrayLike) -> np.ndarray:
    """A float copy of ``value`` that cannot be written to (for arrays a caller gave)."""
    array = np.array(value, dtype=float, copy=True)
    array.flags.writeable = False
    return array


def freeze(*arrays: np.ndarray) -> None:
    """Make arrays the library has just created read-only, in place (no copy)."""
    for array in arrays:
        array.flags.writeable = False


class PoseField:
    """A dataclass field holding a pose as read-only ``(R, p)`` arrays.

    Assigning (in the dataclass's ``__init__``) validates the value with
    :func:`as_se3` (a :class:`ValidPose` is stored as it is); reading returns
    a new ``pin.SE3``, so mutating what was read changes nothing stored. Use
    as ``wMo: PoseField = PoseField()`` in a class decorated with
    :func:`frozen_dataclass`; the field is required.
    """

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name
        self.slot = f"_{name}_Rp"

    @overload
    def __get__(self, instance: None, owner: type) -> PoseField: ...
    @overload
    def __get__(self, instance: object, owner: type) -> pin.SE3: ...
    def __get__(self, instance: object | None, owner: type) -> Any:
        if instance is None:
            raise AttributeError(self.name)  # no default: the dataclass field is required
        R, p = instance.__dict__[self.slot]
        return pin.SE3(R, p)

    def __set__(self, instance: object, value: pin.SE3 | ValidPose | npt.ArrayLike) -> None:
        pose = value if isinstance(value, ValidPose) else as_se3(self.name, value)
        instance.__dict__[self.slot] = (read_only(pose.rotation), read_only(pose.translation))


@dataclass_transform(frozen_default=True, field_specifiers=(dataclasses.field, PoseField))
def frozen_dataclass(*, eq: bool = True, kw_only: bool = False) -> Callable[[type[_T]], type[_T]]:
    """``dataclasses.dataclass(frozen=True, eq=eq, kw_only=kw_only)``.

    Declared as a dataclass transform with :class:`PoseField` as a field
    specifier, so that type checkers know a ``PoseField()`` field has no
    default (its descriptor raises on class access, which the runtime reads
    the same way).
    """
    return dataclasses.dataclass(frozen=True, eq=eq, kw_only=kw_only)
