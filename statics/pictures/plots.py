"""Plots of sweeps (PNG, matplotlib): a trajectory over time, a workspace capacity map.

matplotlib is optional (extra ``plot``); without it these raise
:class:`statics.MissingDependencyError`. The Agg backend draws off-screen.

The output path is checked before anything is drawn (a writable folder, a file
name ending in ``.png``, not a directory or a device), and the PNG is written
through :func:`statics.validation.atomic_output` (a temporary file renamed once
complete): a failure leaves no half-written picture.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from statics.exceptions import InvalidValueError, MissingDependencyError, PathError
from statics.manipulator.sweep import Sweep
from statics.validation import atomic_output, output_path

#: How many of the most loaded joints a trajectory plot draws by name.
LABELLED_JOINTS = 8


def _pyplot() -> Any:
    try:
        import matplotlib
    except ImportError as error:
        raise MissingDependencyError("matplotlib", "plot") from error
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def png_path(name: str, path: object) -> Path:
    """``path`` if a PNG can be written there (:func:`statics.validation.output_path`,
    and a name ending in ``.png``, or ``os.devnull``), checked before any drawing.

    Raises:
        PathError: otherwise.
    """
    target = output_path(name, path)
    if target.suffix.lower() != ".png" and os.path.abspath(target) != os.devnull:
        raise PathError(name, target, "a PNG file name (NAME.png)")
    return target


def _save(figure: Any, name: str, path: Path, dpi: int) -> None:
    """The figure as a PNG at ``path``, atomically."""
    with atomic_output(name, path, "wb") as stream:
        figure.savefig(stream, format="png", dpi=dpi)


def trajectory_plot(
    result: Sweep, path: str | Path, time: np.ndarray | None = None, *, name: str = "path"
) -> Path:
    """Each joint's utilisation over time, the limit (1) drawn and the binding joint named;
    below it, the capacity over time. ``time`` [s] defaults to the configuration index.
    ``name`` names the path in errors (``--plot`` on the command line).

    Raises:
        PathError: ``path`` is not a writable ``.png`` file name (before drawing), or the
            write failed.
    """
    target = png_path(name, path)
    plt = _pyplot()
    t = np.arange(len(result)) if time is None else np.asarray(time)
    with_capacity = result.capacity is not None
    figure, axes = plt.subplots(
        2 if with_capacity else 1,
        1,
        sharex=True,
        figsize=(9, 6.5 if with_capacity else 4),
        squeeze=False,
    )
    top = axes[0, 0]
    peak = result.utilisation.max(axis=0)
    order = np.argsort(peak)[::-1]
    for rank, j in enumerate(order):
        label = result.joint_names[j] if rank < LABELLED_JOINTS else None
        top.plot(t, result.utilisation[:, j], lw=1.6 if rank == 0 else 0.9, label=label)
    top.axhline(1.0, color="k", ls="--", lw=1.2, label="effort limit")
    i, j = result.worst
    top.annotate(
        f"{result.joint_names[j]}: {result.utilisation[i, j]:.2f}",
        (t[i], result.utilisation[i, j]),
        xytext=(8, 8),
        textcoords="offset points",
    )
    top.set_ylabel("utilisation |tau| / limit")
    top.set_title(f"{result.robot}: joint utilisation (binding joint {result.joint_names[j]})")
    top.legend(loc="upper right", fontsize=7, ncol=3)
    if result.capacity is not None:
        bottom = axes[1, 0]
        bottom.plot(t, result.capacity, color="tab:blue")
        k = int(np.argmin(result.capacity))
        bottom.plot(t[k], result.capacity[k], "o", color="tab:red")
        bottom.annotate(
            f"min {result.capacity[k]:.3g}",
            (t[k], result.capacity[k]),
            xytext=(8, 8),
            textcoords="offset points",
        )
        unit = "kg" if result.capacity_quantity == "mass" else "scale"
        bottom.set_ylabel(f"capacity [{unit}]")
    axes[-1, 0].set_xlabel("time [s]" if time is not None else "configuration")
    figure.tight_layout()
    try:
        _save(figure, name, target, 110)
    finally:
        plt.close(figure)
    return target


def workspace_plot(
    result: Sweep, path: str | Path, *, name: str = "path", colour: str = "capacity"
) -> Path:
    """The capacity (or the wrench capacity's force margin) at each object position: a
    3-D scatter and its projections on the horizontal (x-y) and two vertical (x-z, y-z)
    planes, coloured by it. ``name`` names the path in errors (``--plot`` on the command
    line); ``colour``: ``"capacity"`` or ``"force_margin"``.

    Raises:
        PathError: ``path`` is not a writable ``.png`` file name (before drawing), or the
            write failed.
        InvalidValueError: a sweep without the values to colour by.
    """
    target = png_path(name, path)
    plt = _pyplot()
    if colour == "force_margin":
        if result.force_margin is None:
            raise InvalidValueError(
                "result.force_margin", None, "a sweep run with wrench_margin=True"
            )
        c, label, what = result.force_margin, "force margin [N]", "force margin"
    elif colour == "capacity":
        if result.capacity is None:
            raise InvalidValueError("result.capacity", None, "a sweep run with capacity=True")
        unit = "kg" if result.capacity_quantity == "mass" else "scale"
        c, label, what = result.capacity, f"capacity [{unit}]", "capacity"
    else:
        raise InvalidValueError("colour", colour, "'capacity' or 'force_margin'")
    p = result.object_position
    figure = plt.figure(figsize=(11, 9))
    scatter_3d = figure.add_subplot(2, 2, 1, projection="3d")
    points = scatter_3d.scatter(p[:, 0], p[:, 1], p[:, 2], c=c, cmap="viridis", s=8)
    scatter_3d.set(xlabel="x [m]", ylabel="y [m]", zlabel="z [m]", title=f"{what} in 3-D")
    for n, (a, b, title) in enumerate(
        ((0, 1, "top (x-y)"), (0, 2, "side (x-z)"), (1, 2, "front (y-z)"))
    ):
        axis = figure.add_subplot(2, 2, n + 2)
        order = np.argsort(c)  # the largest values drawn on top
        axis.scatter(p[order, a], p[order, b], c=c[order], cmap="viridis", s=8)
        axis.set(xlabel=f"{'xyz'[a]} [m]", ylabel=f"{'xyz'[b]} [m]", title=title, aspect="equal")
    figure.subplots_adjust(hspace=0.35, wspace=0.3, right=0.85)
    bar = figure.add_axes((0.89, 0.2, 0.02, 0.6))  # beside the plots, not over one
    figure.colorbar(points, cax=bar, label=label)
    figure.suptitle(f"{result.robot}: {what} over {len(result)} configurations")
    try:
        _save(figure, name, target, 100)
    finally:
        plt.close(figure)
    return target
