"""Quality of many grasps from stacked arrays: grasp maps, force closure, epsilon L1,
sigma_min and isotropy of N grasps at once (:func:`evaluate_grasps`), the same over
shards here or on a Dask cluster (:func:`evaluate_grasps_chunked`), and seeded random
grasps to evaluate (:func:`random_sphere_grasps`)."""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from statics.analysis.quality.epsilon import SEPARATION_ITERATIONS, l1_epsilons
from statics.analysis.quality.metrics import (
    check_length,
    default_lengths,
    scale_torques,
    singular_values,
)
from statics.analysis.quality.results import BatchQuality, QualityStatus
from statics.distributed import (
    DEFAULT_CHUNK_SIZE,
    check_chunk_size,
    check_client,
    chunk_slices,
    map_chunks,
    progress_bar,
)
from statics.exceptions import InvalidValueError, ResourceLimitError, ShapeError
from statics.limits import MAX_BATCH_BYTES, MAX_CONTACTS, batch_bytes, evaluation_bytes
from statics.model.cones import DEFAULT_EDGES, ConeApproximation, polyhedral_cone
from statics.model.contacts import ContactModel, tangent_frames
from statics.model.spatial import wrench_adjoints
from statics.validation import as_array, as_flag, as_int, as_real, as_real_array, freeze

#: evaluate_grasps builds grasp maps, primitive wrenches and singular values in chunks of this size.
BATCH_CHUNK = 10_000


def batch_grasp_maps(
    points: npt.ArrayLike, normals: npt.ArrayLike, model: ContactModel | str = "soft"
) -> np.ndarray:
    """Grasp maps (N, 6, k d) of N grasps with contacts at ``points`` (N, k, 3) [m] and
    inward ``normals`` (N, k, 3), contact frames from :func:`statics.model.contacts.tangent_frames`:
    the same matrices as ``Grasp.from_points_normals(points[n], normals[n], model)``."""
    points = as_array("points", points, (None, None, 3))
    normals = as_array("normals", normals, points.shape)
    model = ContactModel.parse(model)
    n, k = points.shape[:2]
    R = tangent_frames(normals).reshape(-1, 3, 3)
    blocks = wrench_adjoints(R, points.reshape(-1, 3)) @ model.basis  # (N k, 6, d)
    return blocks.reshape(n, k, 6, model.dim).transpose(0, 2, 1, 3).reshape(n, 6, k * model.dim)


def check_batch_size(grasps: int, contacts: int, edges: int) -> None:
    """Refuse a batch whose arrays would exceed :data:`~statics.limits.MAX_BATCH_BYTES`.

    Raises:
        ResourceLimitError: too many contacts per grasp, or too many grasps for the memory.
    """
    if contacts > MAX_CONTACTS:
        raise ResourceLimitError("contacts per grasp", contacts, f"at most {MAX_CONTACTS}")
    need = batch_bytes(grasps, contacts, edges)
    if need > MAX_BATCH_BYTES:
        most = MAX_BATCH_BYTES // batch_bytes(1, contacts, edges)
        raise ResourceLimitError(
            "number of grasps",
            grasps,
            f"at most {most} grasps of {contacts} contacts with {edges} edges at once "
            f"(they would need {need / 2**30:.1f} GiB, the limit is "
            f"{MAX_BATCH_BYTES / 2**30:.0f} GiB); evaluate them in smaller batches",
        )


def evaluate_grasps(
    points: npt.ArrayLike,
    normals: npt.ArrayLike,
    mu: float = 0.5,
    model: ContactModel | str = "soft",
    gamma: float = 0.02,
    edges: int = DEFAULT_EDGES,
    length: float | None = None,
    progress: bool = False,
    chunk: int = BATCH_CHUNK,
) -> BatchQuality:
    """Force closure, epsilon L1, sigma_min and isotropy of N grasps at once.

    ``points`` (N, k, 3) [m] and inward ``normals`` (N, k, 3), one friction
    model for all contacts, inner cones with ``edges`` edges. Grasp maps,
    primitive wrenches and singular values are built in batch, ``chunk``
    grasps at a time (memory O(chunk), results equal for any chunk); ranks,
    proofs of no force closure and search starts for blocks of them
    (:func:`~statics.analysis.quality.epsilon.l1_epsilons`); the epsilon search
    (compiled where numba imports) runs on the grasps still undecided, and decides
    force closure too (epsilon L1 > 0). Equal to one-by-one
    :func:`~statics.analysis.closure.force_closure` and
    :func:`~statics.analysis.quality.metrics.ferrari_canny` on
    ``Grasp.from_points_normals(...)``.
    """
    points = as_array("points", points, (None, None, 3))
    normals = as_array("normals", normals, points.shape)
    model = ContactModel.parse(model)
    if isinstance(chunk, bool) or not isinstance(chunk, int | np.integer) or chunk < 1:
        raise InvalidValueError("chunk", chunk, "a whole number of grasps >= 1")
    cone = polyhedral_cone(model, mu, gamma, edges, ConeApproximation.INNER)
    n, k = points.shape[:2]
    if n == 0 or k == 0:
        raise ShapeError("points", points.shape, "(N, k, 3) with N >= 1 grasps of k >= 1 contacts")
    check_batch_size(min(n, chunk), k, int(edges))  # one chunk's intermediates at a time
    if not isinstance(progress, (bool, np.bool_)):
        raise InvalidValueError("progress", progress, "True or False")
    user_length = None if length is None else check_length(length)
    lengths, epsilon, sigma, iso = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
    statuses: list[QualityStatus] = []
    for part in chunk_slices(n, chunk):
        lengths[part] = default_lengths(points[part]) if user_length is None else user_length
        G = batch_grasp_maps(points[part], normals[part], model)
        W_L = np.einsum("nrkd,dg->nrkg", G.reshape(-1, 6, k, model.dim), cone.span)
        W_L = W_L.reshape(len(G), 6, -1)
        W_L[:, 3:] *= (1.0 / lengths[part])[:, None, None]  # scale_torques, in place
        s = singular_values(scale_torques(G, lengths[part]))
        sigma[part], iso[part] = s[:, -1], s[:, -1] / s[:, 0]
        for i, result in enumerate(l1_epsilons(W_L, SEPARATION_ITERATIONS), part.start):
            epsilon[i] = result.value
            statuses.append(result.status)
            if progress and (i + 1 == n or (i + 1) % max(1, n // 100) == 0):
                progress_bar(i + 1, n)
    closure = np.array([status is QualityStatus.OK for status in statuses], dtype=bool)
    freeze(closure, epsilon, sigma, iso, lengths)
    return BatchQuality(
        closure,
        epsilon,
        tuple(statuses),
        sigma,
        iso,
        lengths,
        edges,
        ConeApproximation.INNER,
    )


def _evaluate_chunk(
    _: None, points: np.ndarray, normals: np.ndarray, options: dict[str, Any]
) -> tuple[np.ndarray, ...]:
    """One shard of :func:`evaluate_grasps_chunked`: compact arrays (status as codes)."""
    q = evaluate_grasps(points, normals, **options)
    codes = np.array([_QUALITY_STATUSES.index(s) for s in q.epsilon_status], dtype=np.uint8)
    return q.force_closure, q.epsilon, codes, q.sigma_min, q.isotropy, q.length


_QUALITY_STATUSES = tuple(QualityStatus)


def evaluate_grasps_chunked(
    points: npt.ArrayLike,
    normals: npt.ArrayLike,
    mu: float = 0.5,
    model: ContactModel | str = "soft",
    gamma: float = 0.02,
    edges: int = DEFAULT_EDGES,
    length: float | None = None,
    *,
    chunk_size: int = DEFAULT_CHUNK_SIZE,
    client: Any = None,
    progress: bool = False,
) -> BatchQuality:
    """:func:`evaluate_grasps` over shards of ``chunk_size`` grasps, here or on a Dask
    ``client`` (:func:`statics.distributed.map_chunks`); the same numbers as one call,
    gathered into arrays.

    ``points`` and ``normals`` (N, k, 3) may be memory-mapped (``np.load(path,
    mmap_mode="r")``): only one shard per chunk in flight is read into memory. Every
    argument is checked before any shard runs (the arrays a shard at a time).

    Raises:
        InvalidValueError: arrays of strings, complex numbers or booleans, a bad friction,
            model, cone, length, flag or chunk size, a client that is not a running Dask
            client.
        ShapeError, NonFiniteError: badly shaped or non-finite arrays (the shard named).
        ResourceLimitError: too many contacts, or a shard too large for the memory.
    """
    points = as_real_array("points", points, (None, None, 3))
    normals = as_real_array("normals", normals, points.shape)
    shape = points.shape
    if shape[0] == 0 or shape[1] == 0:
        raise ShapeError("points", shape, "(N, k, 3) with N >= 1 grasps of k >= 1 contacts")
    model = ContactModel.parse(model)
    polyhedral_cone(model, mu, gamma, edges, ConeApproximation.INNER)  # mu, gamma, edges
    if length is not None:
        check_length(length)
    progress = as_flag("progress", progress)
    size = check_chunk_size(chunk_size)
    check_batch_size(min(shape[0], size), shape[1], int(edges))
    if evaluation_bytes(shape[0], size) > MAX_BATCH_BYTES:
        most = int(MAX_BATCH_BYTES / (evaluation_bytes(10**6, size) / 10**6))
        raise ResourceLimitError(
            "number of grasps",
            shape[0],
            f"at most about {most} grasps in one call (their results are kept in memory); "
            "evaluate them in parts",
        )
    slices = chunk_slices(shape[0], size)
    for part in slices:
        as_array(f"points[{part.start}:{part.stop}]", points[part], (None, None, 3))
        as_array(f"normals[{part.start}:{part.stop}]", normals[part], (None, None, 3))
    if client is not None:
        check_client(client)
    n = shape[0]
    options = {"mu": mu, "model": model, "gamma": gamma, "edges": edges, "length": length}
    out_closure, out_status = np.zeros(n, dtype=bool), np.zeros(n, dtype=np.uint8)
    out = [np.zeros(n) for _ in range(4)]  # epsilon, sigma_min, isotropy, length
    shards = ((np.asarray(points[s]), np.asarray(normals[s]), options) for s in slices)
    chunks = map_chunks(
        _evaluate_chunk,
        shards,
        client=client,
        sizes=[s.stop - s.start for s in slices],
        progress=progress,
    )
    for s, (closure, epsilon, codes, sigma, iso, lengths) in zip(slices, chunks):
        out_closure[s], out_status[s] = closure, codes
        for array, values in zip(out, (epsilon, sigma, iso, lengths)):
            array[s] = values
    epsilon, sigma, iso, lengths = out
    freeze(out_closure, epsilon, sigma, iso, lengths)
    statuses = tuple(_QUALITY_STATUSES[c] for c in out_status)
    return BatchQuality(
        out_closure, epsilon, statuses, sigma, iso, lengths, edges, ConeApproximation.INNER
    )


def random_sphere_grasps(
    n: int, k: int, seed: int, radius: float = 0.05
) -> tuple[np.ndarray, np.ndarray]:
    """N seeded random grasps of k contacts on a sphere of ``radius`` [m], object frame
    at its centre: ``points`` (n, k, 3) [m] uniform on the sphere and inward ``normals``
    (n, k, 3), unnormalised, tilted from the radial line by about 20 degrees (rms)."""
    n, k = as_int("n", n, 1), as_int("k", k, 1, MAX_CONTACTS)
    seed = as_int("seed", seed, 0)
    radius = as_real("radius", radius, "a finite radius > 0 [m]")
    if radius <= 0.0:
        raise InvalidValueError("radius", radius, "a finite radius > 0 [m]")
    rng = np.random.default_rng(seed)
    points = rng.normal(size=(n, k, 3))
    points *= radius / np.linalg.norm(points, axis=2, keepdims=True)
    normals = -points / radius + 0.3 * rng.normal(size=(n, k, 3))
    return points, normals
