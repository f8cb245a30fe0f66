"""``statics evaluate``: force closure and grasp quality of many grasps, here or on Dask."""

from __future__ import annotations

import argparse
import json
import time
import zipfile
from pathlib import Path

import numpy as np

from statics.analysis.quality import (
    check_batch_size,
    evaluate_grasps,
    evaluate_grasps_chunked,
    random_sphere_grasps,
)
from statics.cli.common import check_cluster_options, dask_client
from statics.exceptions import InvalidValueError
from statics.limits import MAX_INPUT_FILE_BYTES
from statics.model.cones import polyhedral_cone
from statics.model.contacts import ContactModel
from statics.validation import as_int, input_file, write_atomic


def load_grasps(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Arrays 'points' and 'normals' of an .npz file (no pickles), or a one-line error."""
    path = input_file("--grasps", path)
    allowed = "an .npz file (numpy.savez) with arrays 'points' and 'normals' (N, k, 3)"
    try:
        data = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as error:
        reason = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise InvalidValueError("--grasps", str(path), f"{allowed} ({reason})") from None
    if not isinstance(data, np.lib.npyio.NpzFile):
        raise InvalidValueError("--grasps", str(path), f"{allowed}, not a single .npy array")
    try:
        with data:
            return data["points"], data["normals"]
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as error:
        reason = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise InvalidValueError("--grasps", str(path), f"{allowed} ({reason})") from None


def _grasps(args: argparse.Namespace) -> tuple[np.ndarray, np.ndarray, str]:
    """The grasps of ``--grasps`` or ``--random``, and where they come from in words."""
    if args.grasps is not None:
        points, normals = load_grasps(args.grasps)
        return points, normals, str(args.grasps)
    as_int("--random", args.random, 1)
    as_int("--contacts", args.contacts, 1)
    as_int("--seed", args.seed, 0, 2**63 - 1)
    check_batch_size(args.random, args.contacts, args.edges)
    points, normals = random_sphere_grasps(args.random, args.contacts, args.seed)
    source = f"{args.random} random grasps of {args.contacts} contacts (seed {args.seed})"
    return points, normals, source


def run(args: argparse.Namespace) -> int:
    """Check the arguments (before any work: the friction, the cones, the chunk size, the
    cluster flags, the grasps file regular and bounded), evaluate the grasps, print a
    summary, write the JSON (atomically)."""
    gamma = args.gamma if ContactModel.parse(args.model).has_torsion else 0.0
    polyhedral_cone(args.model, args.mu, gamma, args.edges)  # refuses a bad mu, gamma, edges
    as_int("--chunk-size", args.chunk_size, 1)
    check_cluster_options(args)
    if args.grasps is not None:
        input_file("--grasps", args.grasps, MAX_INPUT_FILE_BYTES)
    points, normals, source = _grasps(args)
    quality = (args.mu, args.model, gamma, args.edges)
    start = time.perf_counter()
    with dask_client(args) as client:
        progress = not args.no_progress
        if client is None:
            q = evaluate_grasps(points, normals, *quality, progress=progress)
        else:
            q = evaluate_grasps_chunked(
                points,
                normals,
                *quality,
                chunk_size=args.chunk_size,
                client=client,
                progress=progress,
            )
    elapsed = time.perf_counter() - start
    n = len(q.epsilon)
    closed = q.epsilon[q.force_closure]
    print(f"{source}: {args.model} contacts, mu = {args.mu:g}, inner {args.edges}-edge cones")
    print(f"force closure: {int(q.force_closure.sum())} of {n}")
    if closed.size:
        best = int(np.argmax(q.epsilon))
        print(
            f"epsilon L1 (closure grasps): median {np.median(closed):.4g}, "
            f"max {q.epsilon[best]:.4g} (grasp {best}); torques divided by L = contact radius"
        )
    print(f"{elapsed:.2f} s, {n / elapsed:.0f} grasps/s")
    if args.json is not None:
        data = {
            "force_closure": q.force_closure.tolist(),
            "epsilon_l1": q.epsilon.tolist(),
            "epsilon_status": [s.name for s in q.epsilon_status],
            "sigma_min": q.sigma_min.tolist(),
            "isotropy": q.isotropy.tolist(),
            "length_m": q.length.tolist(),
        }
        write_atomic("--json", args.json, json.dumps(data) + "\n")
        print(f"Wrote {args.json}")
    return 0
