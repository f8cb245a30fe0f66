"""Configurations from files (a trajectory), and sweep results to and from CSV.

A trajectory file is either

- CSV: a header row of joint names (one-dof joints of the model, any order,
  any subset) and optionally a ``time`` (or ``t``) column [s]; one row per
  configuration; UTF-8 (a byte-order mark is allowed). Joints not listed keep
  the values of a default configuration (``robot.q_grasp``); or
- NPY: an (N, nq) array of full configurations, of real numbers (integers or
  floats; no booleans, complex numbers, strings or objects).

Files are checked before they are read: regular (not a pipe, a device or a
directory), readable, at most :data:`~statics.limits.MAX_INPUT_FILE_BYTES`; an
NPY's dtype and shape are read from its header first, and a trajectory has at
most :func:`max_rows` configurations (their array within
:data:`~statics.limits.MAX_SWEEP_BYTES`). Errors name the file and the row
(1 = the header): :class:`FileFormatError` for bad headers, wrong column counts,
values that are not numbers, NaN or infinite entries and undecodable text; an
unknown joint name is a :class:`FileFormatError` whose reason lists the close
matches; :class:`PathError` and :class:`ResourceLimitError` for the file itself.

The result CSV is written through :func:`statics.validation.atomic_output`: a
temporary file renamed onto the output once every row is written, so a failure
or a kill never leaves a half-written file.
"""

from __future__ import annotations

import csv
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from statics.exceptions import FileFormatError, ResourceLimitError, UnknownNameError
from statics.limits import MAX_INPUT_FILE_BYTES, MAX_SWEEP_BYTES
from statics.manipulator.sweep import BUDGET_STATUSES, CAPACITY_STATUSES, Sweep
from statics.validation import (
    as_array,
    atomic_output,
    check_instance,
    input_file,
    output_path,
    read_only,
)

#: Rows formatted at a time by write_result_csv (its memory stays flat).
_ROWS_PER_WRITE = 10_000
#: Rows parsed into one array at a time by the CSV reader.
_ROWS_PER_BLOCK = 10_000
#: Header names taken as the time column.
TIME_COLUMNS = ("time", "t")
#: Most characters of a cell shown in an error message.
_SHOWN = 40


@dataclass(frozen=True, eq=False)
class Trajectory:
    """Configurations read from a file.

    Attributes:
        Q: (N, nq) configurations, read-only.
        time: (N,) [s], or None when the file has no time column.
        joints: the joints the file sets (the others kept their defaults).
    """

    Q: np.ndarray
    time: np.ndarray | None
    joints: tuple[str, ...]


def one_dof_joints(model: pin.Model) -> dict[str, int]:
    """Name -> configuration index of every one-coordinate joint of the model."""
    return {
        name: int(model.idx_qs[j])
        for j, name in enumerate(model.names)
        if j > 0 and model.nqs[j] == 1
    }


def max_rows(nq: int) -> int:
    """The most configurations a trajectory of ``nq`` coordinates may have: their float64
    array within :data:`~statics.limits.MAX_SWEEP_BYTES` (a sweep checks its own,
    larger, need before it starts)."""
    return MAX_SWEEP_BYTES // (8 * max(int(nq), 1))


def read_trajectory(path: str | Path, model: pin.Model, q_default: npt.ArrayLike) -> Trajectory:
    """Configurations from a CSV or NPY file (module docstring), checked before reading.

    Raises:
        PathError: not an existing, regular, readable file (a pipe, a device...).
        ResourceLimitError: a file over :data:`~statics.limits.MAX_INPUT_FILE_BYTES`, or
            more than :func:`max_rows` configurations.
        FileFormatError: a bad header, an unknown joint, a wrong column count, a
            value that is not a finite number, undecodable text, a dtype that is not
            real numbers, or no rows; the row is named.
        InvalidValueError, ShapeError, NonFiniteError: a bad ``model`` or ``q_default``.
    """
    model = check_instance("model", model, pin.Model, "a pinocchio.Model (robot.model)")
    q_default = as_array("q_default", q_default, (model.nq,))
    path = input_file("path", path, MAX_INPUT_FILE_BYTES)
    if path.suffix.lower() == ".npy":
        return _read_npy(path, model)
    return _read_csv(path, model, q_default)


def _npy_header(path: Path) -> tuple[tuple[int, ...], np.dtype[Any]]:
    """The shape and dtype of an NPY file, from its header (the data is not read)."""
    name = str(path)
    try:
        with path.open("rb") as stream:
            version = np.lib.format.read_magic(stream)
            if version == (1, 0):
                shape, _, dtype = np.lib.format.read_array_header_1_0(stream)
            elif version == (2, 0):
                shape, _, dtype = np.lib.format.read_array_header_2_0(stream)
            else:
                raise ValueError(f"NPY format version {version}, not 1.0 or 2.0")
    except (OSError, ValueError, SyntaxError) as error:
        reason = " ".join(str(error).split())[:200]
        raise FileFormatError(name, 0, f"not a readable .npy array ({reason})") from None
    return shape, dtype


def _read_npy(path: Path, model: pin.Model) -> Trajectory:
    name = str(path)
    shape, dtype = _npy_header(path)
    if dtype.kind not in "iuf" or dtype.fields is not None:
        raise FileFormatError(
            name,
            0,
            f"dtype {dtype}; expected real numbers (float64, integers), not "
            "booleans, complex numbers, strings or objects",
        )
    if len(shape) != 2 or shape[1] != model.nq or shape[0] == 0:
        raise FileFormatError(name, 0, f"shape {shape}; expected (N >= 1, {model.nq})")
    if shape[0] > max_rows(model.nq):
        raise ResourceLimitError(
            f"{name} rows", shape[0], f"at most {max_rows(model.nq)} configurations"
        )
    try:
        Q = np.load(path, allow_pickle=False).astype(float, copy=False)
    except (OSError, ValueError, EOFError) as error:
        reason = " ".join(str(error).split())[:200]
        raise FileFormatError(name, 0, f"not a readable .npy array ({reason})") from None
    bad = np.flatnonzero(~np.isfinite(Q).all(axis=1))
    if bad.size:
        raise FileFormatError(name, int(bad[0]), "NaN or infinite entries (row from 0)")
    return Trajectory(read_only(Q), None, tuple(one_dof_joints(model)))


def _header(
    name: str, row: list[str] | None, model: pin.Model
) -> tuple[list[str], int | None, list[tuple[int, int]]]:
    """The header's names, its time column (or None) and the (column, q index) of each
    of its joints."""
    if row is None or not any(cell.strip() for cell in row):
        raise FileFormatError(name, 1, "no header row of joint names")
    header = [cell.strip() for cell in row]
    joints = one_dof_joints(model)
    time_column = next((i for i, h in enumerate(header) if h.lower() in TIME_COLUMNS), None)
    columns: list[tuple[int, int]] = []  # (column, q index)
    for i, joint in enumerate(header):
        if i == time_column:
            continue
        if not joint:
            raise FileFormatError(name, 1, f"column {i + 1} has an empty name")
        if joint not in joints:
            shown = joint if len(joint) <= _SHOWN else joint[:_SHOWN] + "..."
            raise FileFormatError(name, 1, str(UnknownNameError("joint", shown, joints)))
        columns.append((i, joints[joint]))
    names = [header[i] for i, _ in columns]
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise FileFormatError(name, 1, f"joint {repeated[0]!r} appears more than once")
    return header, time_column, columns


def _values(name: str, rows: Iterator[list[str]], width: int, most: int) -> np.ndarray:
    """The rows after the header as finite floats (n, width), parsed a block at a time;
    a bad row is named (2 = the first after the header)."""
    blocks: list[np.ndarray] = []
    block: list[list[float]] = []
    for r, row in enumerate(rows, start=2):
        if len(row) != width:
            raise FileFormatError(name, r, f"{len(row)} columns; the header has {width}")
        if r - 1 > most:
            raise ResourceLimitError(
                f"{name} rows", f"more than {most}", f"at most {most} configurations"
            )
        try:
            block.append([float(cell) for cell in row])
        except ValueError:
            cell = next(c for c in row if not _is_number(c))
            shown = cell if len(cell) <= _SHOWN else cell[:_SHOWN] + "..."
            raise FileFormatError(name, r, f"a value that is not a number: {shown!r}") from None
        if len(block) == _ROWS_PER_BLOCK:
            blocks.append(_finite(name, block, r + 1 - len(block)))
            block = []
    if block:
        blocks.append(_finite(name, block, 2 + _ROWS_PER_BLOCK * len(blocks)))
    if not blocks:
        raise FileFormatError(name, 2, "no configuration rows after the header")
    return np.concatenate(blocks)


def _finite(name: str, block: list[list[float]], first_row: int) -> np.ndarray:
    """A block of rows as an array; its first row with NaN or inf is named."""
    values = np.array(block)
    bad = np.flatnonzero(~np.isfinite(values).all(axis=1))
    if bad.size:
        raise FileFormatError(name, first_row + int(bad[0]), "NaN or infinite values")
    return values


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def _read_csv(path: Path, model: pin.Model, q_default: np.ndarray) -> Trajectory:
    name = str(path)
    reader: Any = None
    try:
        with path.open(newline="", encoding="utf-8-sig") as stream:
            reader = csv.reader(stream)
            header, time_column, columns = _header(name, next(reader, None), model)
            values = _values(name, reader, len(header), max_rows(model.nq))
    except (OSError, UnicodeDecodeError, csv.Error) as error:
        row = 0 if reader is None else reader.line_num
        reason = " ".join(str(error).split())[:200]
        raise FileFormatError(name, row, f"cannot read it as UTF-8 CSV text ({reason})") from None
    Q = np.tile(q_default, (len(values), 1))
    for i, index in columns:
        Q[:, index] = values[:, i]
    time = None if time_column is None else read_only(values[:, time_column])
    joints = tuple(header[i] for i, _ in columns)
    return Trajectory(read_only(Q), time, joints)


def result_columns(result: Sweep) -> dict[str, np.ndarray]:
    """The columns of :func:`write_result_csv` (name -> (N,) array)."""
    columns: dict[str, np.ndarray] = {
        "status": np.array([BUDGET_STATUSES[c].value for c in result.status]),
        "margin": result.margin,
        "most_loaded_joint": np.array(result.joint_names)[result.most_loaded],
    }
    if result.capacity is not None and result.capacity_status is not None:
        columns[f"capacity_{result.capacity_quantity}"] = result.capacity
        columns["capacity_status"] = np.array(
            [CAPACITY_STATUSES[c].value for c in result.capacity_status]
        )
    if result.force_margin is not None and result.torque_margin is not None:
        columns["force_margin_n"] = result.force_margin
        columns["torque_margin_n_m"] = result.torque_margin
    for axis, values in zip("xyz", result.object_position.T):
        columns[f"object_{axis}"] = values
    for name, values in zip(result.joint_names, result.utilisation.T):
        columns[f"utilisation:{name}"] = values
    for name, values in zip(result.contact_names, result.friction_utilisation.T):
        columns[f"friction:{name}"] = values
    return columns


def write_result_csv(
    path: str | Path,
    result: Sweep,
    time: npt.ArrayLike | None = None,
    Q: npt.ArrayLike | None = None,
    joints: Sequence[str] = (),
    model: pin.Model | None = None,
    *,
    name: str = "path",
) -> Path:
    """A CSV of the sweep: one row per configuration, floats written exactly (``repr``).

    Columns: ``index``, ``time`` (if given), the joints of ``joints`` from ``Q``
    (``model`` names their indices), then :func:`result_columns`. Every argument is
    checked first; the rows are written, a block at a time, to a temporary file that
    is renamed onto ``path`` once complete (:func:`statics.validation.atomic_output`).
    ``name`` names the path in errors (``--out`` on the command line).

    Raises:
        PathError: ``path`` cannot be written (checked first), or the write failed.
        InvalidValueError, ShapeError, NonFiniteError: a bad result, time or ``Q``.
        UnknownNameError: a joint of ``joints`` that is not a one-dof joint of ``model``.
    """
    target = output_path(name, path)
    result = check_instance("result", result, Sweep, "a statics.Sweep (statics.sweep(...))")
    columns: dict[str, np.ndarray] = {"index": np.arange(len(result))}
    if time is not None:
        columns["time"] = as_array("time", time, (len(result),))
    if Q is not None and model is not None:
        model = check_instance("model", model, pin.Model, "a pinocchio.Model (robot.model)")
        Q = as_array("Q", Q, (len(result), model.nq))
        indices = one_dof_joints(model)
        for joint in joints:
            if joint not in indices:
                raise UnknownNameError("joint", joint, indices)
            columns[f"q:{joint}"] = Q[:, indices[joint]]
    columns |= result_columns(result)
    with atomic_output(name, target, "w") as stream:
        _write_rows(stream, columns, len(result))
    return target


def _write_rows(stream: IO[str], columns: dict[str, np.ndarray], n: int) -> None:
    writer = csv.writer(stream)
    writer.writerow(columns)
    for start in range(0, n, _ROWS_PER_WRITE):
        block = [c[start : start + _ROWS_PER_WRITE] for c in columns.values()]
        cells = [[repr(float(v)) if c.dtype.kind == "f" else str(v) for v in c] for c in block]
        writer.writerows(zip(*cells))


def read_result_csv(path: str | Path) -> dict[str, np.ndarray]:
    """The columns of a :func:`write_result_csv` file: floats where they parse, else strings.

    Raises:
        PathError: not an existing, regular, readable file.
        ResourceLimitError: over :data:`~statics.limits.MAX_INPUT_FILE_BYTES`.
        FileFormatError: not UTF-8 CSV text, no header, or rows of other lengths.
    """
    path = input_file("path", path, MAX_INPUT_FILE_BYTES)
    name = str(path)
    try:
        with path.open(newline="", encoding="utf-8") as stream:
            rows = list(csv.reader(stream))
    except (OSError, UnicodeDecodeError, csv.Error) as error:
        reason = " ".join(str(error).split())[:200]
        raise FileFormatError(name, 0, f"cannot read it as UTF-8 CSV text ({reason})") from None
    if not rows:
        raise FileFormatError(name, 1, "no header row")
    header, data = rows[0], rows[1:]
    for r, row in enumerate(data, start=2):
        if len(row) != len(header):
            raise FileFormatError(name, r, f"{len(row)} columns; the header has {len(header)}")
    columns = {}
    for i, column in enumerate(header):
        cells = [row[i] for row in data]
        try:
            columns[column] = np.array([float(c) for c in cells])
        except ValueError:
            columns[column] = np.array(cells)
    return columns
