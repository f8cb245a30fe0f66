"""Batch work in chunks, on this process or on a Dask cluster, results in submission order.

A batch of N items (configurations, grasps) is cut into chunks of
``chunk_size``; each chunk is one task whose result is a few compact arrays,
written by the caller into arrays preallocated for all N. At most
``max_in_flight`` chunks are submitted at once, so a batch of 10^6 items
holds the intermediates of only a few chunks.

On a cluster (``client``, a ``dask.distributed.Client``) a task that needs a
robot gets it from a *recipe*: a picklable callable with no arguments that
builds it (``functools.partial(robots.load, "ur5_allegro")``). Each worker
process builds it once and keeps it (:func:`worker_builds` counts the builds);
only the recipe, never the built robot and its meshes, travels with a task.
The robot's own process keeps the one it was given for serial work.

Chunk boundaries depend only on N and ``chunk_size``, so a chunk gives the
same numbers wherever it runs: cluster and serial results are identical.

The machinery is generic: the chunked tasks of the library (the sweep, the chunked
grasp evaluation) live with their features and import it from here.
"""

from __future__ import annotations

import collections
import os
import pickle
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from typing import Any, TypeVar

import numpy as np

from statics.exceptions import InvalidValueError, MissingDependencyError

#: Items per chunk unless told otherwise.
DEFAULT_CHUNK_SIZE = 1024
#: Chunks submitted to a cluster per worker thread before the first result is collected.
IN_FLIGHT_PER_THREAD = 2

#: The allocator settings of the workers of :func:`local_client` (Dask configuration).
#: Dask's nannies start workers with ``MALLOC_TRIM_THRESHOLD_=65536``, which turns off
#: glibc's dynamic mmap threshold, so every array above 128 KiB is mapped and unmapped
#: again; it is left unset. Tasks run in a worker thread, whose own glibc arena was
#: seen to make a sweep chunk up to 1.9x slower than in a main thread; with
#: ``MALLOC_ARENA_MAX=1`` every thread allocates from the main arena.
WORKER_ENVIRON = {
    "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
    "distributed.nanny.pre-spawn-environ.MALLOC_ARENA_MAX": 1,
}

R = TypeVar("R")

_built: dict[bytes, Any] = {}
_builds: collections.Counter[bytes] = collections.Counter()
_build_lock = threading.Lock()


def check_chunk_size(chunk_size: int) -> int:
    """``chunk_size`` as an int >= 1; :class:`InvalidValueError` otherwise."""
    if isinstance(chunk_size, bool) or not isinstance(chunk_size, (int, np.integer)):
        raise InvalidValueError("chunk_size", chunk_size, "an integer >= 1")
    if chunk_size < 1:
        raise InvalidValueError("chunk_size", chunk_size, "an integer >= 1")
    return int(chunk_size)


def chunk_slices(n: int, chunk_size: int) -> list[slice]:
    """Consecutive slices of at most ``chunk_size`` covering ``range(n)``."""
    size = check_chunk_size(chunk_size)
    return [slice(start, min(start + size, n)) for start in range(0, n, size)]


def built(recipe: Callable[[], R]) -> R:
    """What ``recipe()`` builds, built once per process and kept (keyed by the pickled recipe)."""
    key = pickle.dumps(recipe)
    with _build_lock:
        if key not in _built:
            _built[key] = recipe()
            _builds[key] += 1
        return _built[key]


def worker_builds() -> int:
    """How many objects this process has built from recipes (one per distinct recipe)."""
    return sum(_builds.values())


def _run_built(task: Callable[..., R], recipe: Callable[[], Any] | None, *args: Any) -> R:
    """A task run on a worker: its first argument is the recipe's object (or None)."""
    return task(None if recipe is None else built(recipe), *args)


def progress_bar(done: int, total: int, started: float | None = None) -> None:
    """A one-line progress bar on stderr, with the items per second since ``started``
    (a ``time.perf_counter()`` reading) if given."""
    filled = 30 * done // max(total, 1)
    line = f"\r[{'#' * filled}{'.' * (30 - filled)}] {done}/{total}"
    if started is not None:
        line += f" ({done / max(time.perf_counter() - started, 1e-9):.0f}/s)"
    sys.stderr.write(line)
    if done >= total:
        sys.stderr.write("\n")
    sys.stderr.flush()


def map_chunks(
    task: Callable[..., R],
    chunk_args: Iterable[tuple[Any, ...]],
    *,
    local: Any = None,
    recipe: Callable[[], Any] | None = None,
    client: Any = None,
    sizes: Iterable[int] = (),
    progress: bool = False,
    max_in_flight: int | None = None,
) -> Iterator[R]:
    """``task(obj, *args)`` for each ``args`` of ``chunk_args``, yielded in order.

    Args:
        task: a module-level function (workers import it by name).
        chunk_args: the other arguments of each chunk (pickled to the workers).
        local: ``obj`` when the tasks run here (``client`` is None).
        recipe: builds ``obj`` on each worker (once per worker); needed with a
            client when the task uses ``obj``.
        client: a ``dask.distributed.Client``, or None to run here, one chunk at a time.
        sizes: items in each chunk, for the progress bar.
        progress: print a progress bar on stderr.
        max_in_flight: chunks submitted ahead of the one being collected; default
            :data:`IN_FLIGHT_PER_THREAD` per worker thread of the cluster.
    """
    sizes = list(sizes)
    total, done, started = sum(sizes), 0, time.perf_counter()
    if client is None:
        results: Iterator[R] = (task(local, *args) for args in chunk_args)
    else:
        results = _cluster_results(client, task, recipe, iter(chunk_args), max_in_flight)
    for i, result in enumerate(results):
        if progress and sizes:
            done += sizes[i]
            progress_bar(done, total, started)
        yield result


def _cluster_results(
    client: Any,
    task: Callable[..., R],
    recipe: Callable[[], Any] | None,
    chunk_args: Iterator[tuple[Any, ...]],
    max_in_flight: int | None,
) -> Iterator[R]:
    """Submit chunks as earlier ones finish (a bounded queue); results in submission order."""
    if max_in_flight is None:
        threads = sum(client.nthreads().values())
        max_in_flight = IN_FLIGHT_PER_THREAD * max(threads, 1)
    pending: collections.deque[Any] = collections.deque()
    for args in chunk_args:
        pending.append(client.submit(_run_built, task, recipe, *args, pure=False))
        if len(pending) >= max_in_flight:
            yield pending.popleft().result()
    while pending:
        yield pending.popleft().result()


def local_client(n_workers: int) -> Any:
    """A ``dask.distributed.Client`` on a new ``LocalCluster`` of ``n_workers`` processes,
    one thread each (close it with ``client.close(); client.cluster.close()``).

    Raises:
        InvalidValueError: ``n_workers < 1``.
        MissingDependencyError: dask.distributed is not installed (extra ``dist``).
    """
    if n_workers < 1:
        raise InvalidValueError("workers", n_workers, "at least 1")
    distributed = _distributed()
    import dask

    with dask.config.set(WORKER_ENVIRON):
        cluster = distributed.LocalCluster(
            n_workers=n_workers, threads_per_worker=1, processes=True, dashboard_address=None
        )
    return distributed.Client(cluster)


def trimming_workers(client: Any) -> list[str]:
    """Addresses of the cluster's workers that run with ``MALLOC_TRIM_THRESHOLD_`` set
    (Dask's nanny default: a sweep is slower there, see :data:`WORKER_ENVIRON`)."""
    found = client.run(_trim_threshold)
    return sorted(address for address, value in found.items() if value is not None)


def _trim_threshold() -> str | None:
    return os.environ.get("MALLOC_TRIM_THRESHOLD_")


def connect(address: str) -> Any:
    """A ``dask.distributed.Client`` connected to the scheduler at ``address``
    (``tcp://host:8786``); :class:`MissingDependencyError` without dask.distributed."""
    return _distributed().Client(address)


def _distributed() -> Any:
    try:
        import distributed
    except ImportError as error:
        raise MissingDependencyError("dask[distributed]", "dist") from error
    return distributed
