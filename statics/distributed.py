"""Batch work in chunks, on this process or on a Dask cluster, results in submission order.

A batch of N items (configurations, grasps) is cut into chunks of
``chunk_size``; each chunk is one task whose result is a few compact arrays,
written by the caller into arrays preallocated for all N. At most
``max_in_flight`` chunks are submitted at once, so a batch of 10^6 items
holds the intermediates of only a few chunks.

On a cluster (``client``, a ``dask.distributed.Client``) a task that needs a
robot gets it from a *recipe*: a picklable callable with no arguments that
builds it (``functools.partial(robots.load, "ur5_allegro")``, or a function of
the user's own script, which Dask's cloudpickle sends by value). Each worker
process builds it once and keeps it (:func:`worker_builds` counts the builds),
keyed by a digest of the recipe's pickle computed once on the client
(:class:`Recipe`); only the recipe, never the built robot and its meshes,
travels with a task. What it builds is checked where it is built (a
:class:`Recipe`'s ``check``). The robot's own process keeps the one it was
given for serial work.

Arguments are checked before anything is submitted: a client must be a running
``dask.distributed.Client`` with a worker; a recipe a picklable callable with no
arguments; :func:`connect` refuses an address that is not one and a scheduler
that does not answer, or has no worker, within its time-out
(:data:`~statics.limits.DEFAULT_SCHEDULER_TIMEOUT`); :func:`local_client` at most
:func:`~statics.limits.max_workers` workers.

Chunk boundaries depend only on N and ``chunk_size``, so a chunk gives the
same numbers wherever it runs: cluster and serial results are identical.

The machinery is generic: the chunked tasks of the library (the sweep, the chunked
grasp evaluation) live with their features and import it from here.
"""

from __future__ import annotations

import asyncio
import collections
import hashlib
import importlib
import inspect
import os
import pickle
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np

from statics.exceptions import (
    InvalidValueError,
    MissingDependencyError,
    ResourceLimitError,
    describe,
)
from statics.limits import (
    DEFAULT_SCHEDULER_TIMEOUT,
    MAX_CHUNKS,
    MAX_WORKERS_PER_CORE,
    max_workers,
)
from statics.validation import as_flag, as_int, as_timeout

#: Items per chunk unless told otherwise.
DEFAULT_CHUNK_SIZE = 1024
#: Chunks submitted to a cluster per worker thread before the first result is collected.
IN_FLIGHT_PER_THREAD = 2
#: Schemes of Dask addresses (``SCHEME://HOST:PORT``; ``HOST:PORT`` is ``tcp``).
SCHEMES = ("tcp", "tls", "ws", "wss", "ucx", "inproc")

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

_RECIPE = (
    "a picklable callable with no arguments that builds the object on each worker, "
    "e.g. functools.partial(robots.load, name) or a module-level function"
)


def check_chunk_size(chunk_size: int) -> int:
    """``chunk_size`` as an int >= 1; :class:`InvalidValueError` otherwise."""
    if isinstance(chunk_size, bool) or not isinstance(chunk_size, (int, np.integer)):
        raise InvalidValueError("chunk_size", chunk_size, "an integer >= 1")
    if chunk_size < 1:
        raise InvalidValueError("chunk_size", chunk_size, "an integer >= 1")
    return int(chunk_size)


def chunk_slices(n: int, chunk_size: int) -> list[slice]:
    """Consecutive slices of at most ``chunk_size`` covering ``range(n)``.

    Raises:
        InvalidValueError: ``n`` not an integer >= 0, a bad ``chunk_size``.
        ResourceLimitError: more than :data:`~statics.limits.MAX_CHUNKS` chunks.
    """
    size = check_chunk_size(chunk_size)
    count = as_int("n", n, 0)
    chunks = -(-count // size)
    if chunks > MAX_CHUNKS:
        raise ResourceLimitError(
            "chunk_size",
            size,
            f"at least {-(-count // MAX_CHUNKS)} for {count} items: at most {MAX_CHUNKS} "
            f"chunks (each is a task), not {chunks}",
        )
    return [slice(start, min(start + size, count)) for start in range(0, count, size)]


@dataclass(frozen=True, eq=False)
class Recipe:
    """A recipe checked on the client (:func:`check_recipe`).

    Attributes:
        build: the callable with no arguments that builds the object.
        key: the key of the object in each worker's cache: a digest of the recipe's
            pickle (cloudpickle's, which pickles a function of ``__main__`` by value).
        check: called where the object is built as ``check(name, obj)``; raises a
            :class:`~statics.exceptions.StaticsError` for an object the tasks cannot use
            (``name`` names the recipe). None: no check.
    """

    build: Callable[[], Any]
    key: bytes
    check: Callable[[str, Any], object] | None = None

    def __call__(self) -> Any:
        """What ``build()`` returns, checked. A refused object is named in the error by its
        description only: the error travels back from a worker, a robot with its meshes
        would travel with it."""
        obj = self.build()
        if self.check is None:
            return obj
        try:
            self.check(f"the object built by recipe {describe(self.build)}", obj)
        except InvalidValueError as error:
            refused = error
        else:
            return obj
        # Raised outside the handler, so that the refused object is not its context either.
        raise InvalidValueError(refused.name, _Described(obj), refused.allowed)


class _Described:
    """A value shown in an error message by its description alone (it pickles small)."""

    def __init__(self, value: object) -> None:
        self.text = describe(value)

    def __repr__(self) -> str:
        return self.text


def _pickled(recipe: object) -> bytes:
    try:
        cloudpickle = importlib.import_module("cloudpickle")  # Dask's; untyped
    except ImportError:  # no Dask: plain pickle
        return pickle.dumps(recipe)
    return bytes(cloudpickle.dumps(recipe))


def check_recipe(recipe: object, check: Callable[[str, Any], object] | None = None) -> Recipe:
    """``recipe`` as a :class:`Recipe` (its key computed here, once), with ``check``.
    A :class:`Recipe` is returned as it is when no other ``check`` is given.

    Raises:
        InvalidValueError: not callable, not callable without arguments, or not
            picklable (a string, a number, ``robots.load`` itself, a local object
            holding a lock...).
    """
    if isinstance(recipe, Recipe):
        return recipe if check is None else Recipe(recipe.build, recipe.key, check)
    if not callable(recipe):
        raise InvalidValueError("recipe", recipe, _RECIPE)
    try:
        inspect.signature(recipe).bind()
    except TypeError:
        raise InvalidValueError("recipe", recipe, f"{_RECIPE}; this one needs arguments") from None
    except ValueError:  # no signature to read (some builtins): let the call tell
        pass
    try:
        key = hashlib.sha256(_pickled(recipe)).digest()
    except Exception as error:  # pickling raises many kinds (PicklingError, TypeError...)
        reason = " ".join(str(error).split())[:120] or type(error).__name__
        raise InvalidValueError(
            "recipe", recipe, f"{_RECIPE}; it cannot be pickled ({reason})"
        ) from None
    return Recipe(recipe, key, check)


def built(recipe: Callable[[], R], key: bytes | None = None) -> R:
    """What ``recipe()`` builds, built once per process and kept, under ``key`` (default:
    the :class:`Recipe`'s key, or a digest of the recipe's pickle computed here).

    Raises:
        InvalidValueError: ``recipe`` cannot be pickled (no key given).
        StaticsError: the recipe's own error, or its check's.
    """
    if key is None:
        key = (recipe if isinstance(recipe, Recipe) else check_recipe(recipe)).key
    with _build_lock:
        if key not in _built:
            _built[key] = recipe()
            _builds[key] += 1
        return _built[key]


def worker_builds() -> int:
    """How many objects this process has built from recipes (one per distinct recipe)."""
    return sum(_builds.values())


def _run_built(task: Callable[..., R], recipe: Recipe | None, *args: Any) -> R:
    """A task run on a worker: its first argument is the recipe's object (or None)."""
    return task(None if recipe is None else built(recipe, recipe.key), *args)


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

    The arguments are checked here, before any chunk runs or is submitted.

    Args:
        task: a module-level function (workers import it by name).
        chunk_args: the other arguments of each chunk, tuples (pickled to the workers).
        local: ``obj`` when the tasks run here (``client`` is None).
        recipe: builds ``obj`` on each worker (once per worker); needed with a
            client when the task uses ``obj``. A callable (:func:`check_recipe`), or a
            :class:`Recipe` whose check each worker applies to what it builds.
        client: a running ``dask.distributed.Client``, or None to run here, one chunk
            at a time (:func:`check_client`).
        sizes: items in each chunk, for the progress bar.
        progress: print a progress bar on stderr.
        max_in_flight: chunks submitted ahead of the one being collected; default
            :data:`IN_FLIGHT_PER_THREAD` per worker thread of the cluster.

    Raises:
        InvalidValueError: a bad argument (named), before any work.
    """
    if not callable(task):
        raise InvalidValueError("task", task, "a module-level function task(obj, *args)")
    progress = as_flag("progress", progress)
    in_flight = None if max_in_flight is None else as_int("max_in_flight", max_in_flight, 1)
    if isinstance(chunk_args, (str, bytes)) or not isinstance(chunk_args, Iterable):
        raise InvalidValueError("chunk_args", chunk_args, "an iterable of argument tuples")
    if isinstance(sizes, (str, bytes)) or not isinstance(sizes, Iterable):
        raise InvalidValueError("sizes", sizes, "an iterable of chunk sizes")
    counts = [as_int("sizes", size, 0) for size in sizes]
    if client is None:
        return _chunk_results(task, iter(chunk_args), local, counts, progress)
    check_client(client)
    checked = None if recipe is None else check_recipe(recipe)
    results = _cluster_results(client, task, checked, iter(chunk_args), in_flight)
    return _progress(results, counts, progress)


def _arguments(chunk_args: Iterator[Any]) -> Iterator[tuple[Any, ...]]:
    for args in chunk_args:
        if not isinstance(args, tuple):
            raise InvalidValueError("chunk_args", args, "tuples of a chunk's arguments")
        yield args


def _chunk_results(
    task: Callable[..., R], chunk_args: Iterator[Any], local: Any, sizes: list[int], show: bool
) -> Iterator[R]:
    """The chunks run here, one at a time."""
    results = (task(local, *args) for args in _arguments(chunk_args))
    return _progress(results, sizes, show)


def _progress(results: Iterator[R], sizes: list[int], show: bool) -> Iterator[R]:
    total, done, started = sum(sizes), 0, time.perf_counter()
    for i, result in enumerate(results):
        if show and i < len(sizes):
            done += sizes[i]
            progress_bar(done, total, started)
        yield result


def _cluster_results(
    client: Any,
    task: Callable[..., R],
    recipe: Recipe | None,
    chunk_args: Iterator[Any],
    max_in_flight: int | None,
) -> Iterator[R]:
    """Submit chunks as earlier ones finish (a bounded queue); results in submission order."""
    if max_in_flight is None:
        threads = sum(client.nthreads().values())
        max_in_flight = IN_FLIGHT_PER_THREAD * max(threads, 1)
    pending: collections.deque[Any] = collections.deque()
    for args in _arguments(chunk_args):
        pending.append(client.submit(_run_built, task, recipe, *args, pure=False))
        if len(pending) >= max_in_flight:
            yield pending.popleft().result()
    while pending:
        yield pending.popleft().result()


def check_client(client: object, timeout: float = DEFAULT_SCHEDULER_TIMEOUT) -> Any:
    """``client`` if it is a running, synchronous ``dask.distributed.Client`` whose cluster
    has a worker (waiting at most ``timeout`` [s] for one to join).

    Raises:
        InvalidValueError: anything else (an address string, another object, a closed
            client, a cluster without workers).
    """
    distributed = _distributed_or_none()
    if distributed is None or not isinstance(client, distributed.Client):
        raise InvalidValueError(
            "client",
            client,
            "a dask.distributed.Client (statics.distributed.connect(address) or "
            "local_client(n)), or None to run here",
        )
    if client.status != "running" or client.asynchronous:
        raise InvalidValueError(
            "client", client, f"a running, synchronous client (this one is {client.status})"
        )
    if not client.nthreads():
        seconds = as_timeout("timeout", timeout)
        try:
            client.wait_for_workers(1, timeout=seconds)
        except (TimeoutError, asyncio.TimeoutError, OSError):
            raise InvalidValueError(
                "client", client, f"a cluster with a worker (none joined within {seconds:g} s)"
            ) from None
    return client


def check_workers(name: str, n_workers: object) -> int:
    """``n_workers`` as an int in ``[1, max_workers()]`` (:data:`MAX_WORKERS_PER_CORE` per
    core of this machine); :class:`InvalidValueError` otherwise."""
    most = max_workers()
    if (
        isinstance(n_workers, (bool, np.bool_))
        or not isinstance(n_workers, (int, np.integer))
        or not 1 <= n_workers <= most
    ):
        raise InvalidValueError(
            name,
            n_workers,
            f"an integer in [1, {most}] ({MAX_WORKERS_PER_CORE} per core of this machine)",
        )
    return int(n_workers)


def local_client(n_workers: int, timeout: float = DEFAULT_SCHEDULER_TIMEOUT) -> Any:
    """A ``dask.distributed.Client`` on a new ``LocalCluster`` of ``n_workers`` processes,
    one thread each (close it with ``client.close(); client.cluster.close()``); the
    client waits at most ``timeout`` [s] for the cluster to answer.

    Raises:
        InvalidValueError: ``n_workers`` not an integer in ``[1, max_workers()]``
            (:data:`~statics.limits.MAX_WORKERS_PER_CORE` per core), a bad ``timeout``.
        MissingDependencyError: dask.distributed is not installed (extra ``dist``).
    """
    workers = check_workers("workers", n_workers)
    seconds = as_timeout("timeout", timeout)
    distributed = _distributed()
    import dask

    with dask.config.set(WORKER_ENVIRON):
        cluster = distributed.LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
        )
    return distributed.Client(cluster, timeout=seconds)


def trimming_workers(client: Any) -> list[str]:
    """Addresses of the cluster's workers that run with ``MALLOC_TRIM_THRESHOLD_`` set
    (Dask's nanny default: a sweep is slower there, see :data:`WORKER_ENVIRON`)."""
    found = check_client(client).run(_trim_threshold)
    return sorted(address for address, value in found.items() if value is not None)


def _trim_threshold() -> str | None:
    return os.environ.get("MALLOC_TRIM_THRESHOLD_")


def check_address(name: str, address: object) -> str:
    """``address`` if it reads as a Dask scheduler's: ``SCHEME://HOST:PORT`` (a scheme of
    :data:`SCHEMES`, a port in 1..65535) or ``HOST:PORT``; nothing is contacted.

    Raises:
        InvalidValueError: otherwise (not a string, spaces, no port...).
    """
    allowed = "a Dask scheduler address SCHEME://HOST:PORT, e.g. tcp://host:8786"
    if not isinstance(address, str) or not 0 < len(address) <= 1000:
        raise InvalidValueError(name, address, allowed)
    scheme, sep, location = address.partition("://")
    if not sep:
        scheme, location = "tcp", address
    if scheme not in SCHEMES or any(c.isspace() for c in address):
        raise InvalidValueError(name, address, f"{allowed} (schemes: {', '.join(SCHEMES)})")
    if scheme == "inproc":
        return address
    host, colon, port = location.rpartition(":")
    if not colon or not host.strip("[]") or not port.isdigit() or not 1 <= int(port) <= 65535:
        raise InvalidValueError(name, address, f"{allowed} (a host and a port in 1..65535)")
    return address


def connect(address: str, timeout: float = DEFAULT_SCHEDULER_TIMEOUT) -> Any:
    """A ``dask.distributed.Client`` connected to the scheduler at ``address``
    (``tcp://host:8786``) that answered, and has a worker, within ``timeout`` [s].

    Raises:
        InvalidValueError: not an address (:func:`check_address`), a bad ``timeout``,
            or no scheduler answered (refused, silent, no worker) within ``timeout``.
        MissingDependencyError: dask.distributed is not installed (extra ``dist``).
    """
    address = check_address("scheduler", address)
    seconds = as_timeout("timeout", timeout)
    distributed = _distributed()
    reason = _no_answer(distributed, address, seconds)
    if reason is None:
        try:
            client = distributed.Client(address, timeout=seconds)
        except (OSError, TimeoutError, asyncio.TimeoutError) as error:
            reason = " ".join(str(error).split())[:200] or type(error).__name__
    if reason is not None:
        raise InvalidValueError(
            "scheduler", address, f"a Dask scheduler that answers within {seconds:g} s; {reason}"
        )
    try:
        return check_client(client, seconds)
    except InvalidValueError:
        client.close()
        raise


def _no_answer(distributed: Any, address: str, seconds: float) -> str | None:
    """None if a Dask peer at ``address`` completes Dask's handshake within ``seconds``,
    else why not. Dask's own connect waits for the handshake without a time-out (a
    port that accepts and never answers would hang it): this bounds it, in a thread
    of its own so that neither a running event loop nor a stuck name lookup matters."""
    outcome: list[BaseException | None] = []

    async def handshake() -> None:  # Dask's connect gives up at ``seconds`` itself
        connecting = distributed.comm.connect(address, timeout=seconds)
        comm = await asyncio.wait_for(connecting, seconds + 1.0)
        await comm.close()

    def probe() -> None:
        try:
            asyncio.run(handshake())
            outcome.append(None)
        except BaseException as error:  # handed to the caller, which classifies it
            outcome.append(error)

    thread = threading.Thread(target=probe, name="statics-scheduler-probe", daemon=True)
    thread.start()
    thread.join(seconds + 2.0)
    if not outcome:
        return f"no answer within {seconds:g} s"
    error = outcome[0]
    if error is None:
        return None
    if isinstance(error, (TimeoutError, asyncio.TimeoutError)):
        return f"it accepted the connection but gave no Dask handshake within {seconds:g} s"
    if not isinstance(error, Exception):
        raise error
    return " ".join(str(error).split())[:200] or type(error).__name__


def _distributed_or_none() -> Any:
    try:
        import distributed
    except ImportError:
        return None
    return distributed


def _distributed() -> Any:
    distributed = _distributed_or_none()
    if distributed is None:
        raise MissingDependencyError("dask[distributed]", "dist")
    return distributed
