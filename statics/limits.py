"""Resource limits of the library, each with its reason (one place; listed in the README).

A leaf module (it imports nothing of the project): validation refuses inputs
beyond these bounds with a typed error before any work starts, instead of
running for minutes, running out of memory or returning round-off as an answer.
"""

from __future__ import annotations

import os

#: Largest number of polygon edges of a polyhedral friction cone. The face and span
#: counts grow linearly with it and the epsilon search's hulls faster; 64 edges already
#: approximate the friction disc to ``1 - cos(pi / 64)`` = 0.12 %.
MAX_EDGES = 64

#: Smallest non-zero friction coefficient, ``mu`` [-] or ``gamma`` [m]. Cone faces hold
#: ``1 / mu`` and ``1 / gamma``: below 1e-12 they overflow to inf (5e-324) or swamp the
#: ``f_z`` coefficient -1 by more than the 1e-12 relative accuracy of the solvers.
MIN_FRICTION_COEFFICIENT = 1e-12
#: Largest friction coefficient, ``mu`` [-] or ``gamma`` [m], for the same reason (spans
#: hold ``mu`` and ``gamma``): beyond 1e12 the cone is a half-space to round-off.
MAX_FRICTION_COEFFICIENT = 1e12

#: Largest magnitude of a length [m] (points, mesh vertices, sizes): squares and cross
#: products of larger values lose every digit next to the object's own size (1e300 m
#: overflows to inf in ``|p|^2``). 1e6 m covers any object a robot holds, in any frame.
MAX_LENGTH = 1e6

#: Largest magnitude of a mass [kg] or of a load [N, N m]: 1e12 is far above any
#: robot's payload, and keeps products with gravity and lever arms finite and exact
#: to round-off (a 1e300 kg mass overflows the solvers' residuals to NaN).
MAX_LOAD = 1e12

#: Largest number of vertices read from a mesh file: the convex hull (qhull) of more
#: takes seconds and its picture hundreds of MB; decimate larger meshes first.
MAX_MESH_VERTICES = 1_000_000

#: Largest memory [bytes] a batch evaluation may allocate at once (2 GiB): the arrays
#: of ``evaluate_grasps`` grow linearly with the number of grasps (see
#: :func:`batch_bytes`); larger batches are refused (split them into files).
MAX_BATCH_BYTES = 2 * 1024**3

#: Largest number of contacts of one grasp (or of one batch grasp).
MAX_CONTACTS = 64


def batch_bytes(grasps: int, contacts: int, edges: int, dim: int = 4) -> int:
    """Bytes that ``evaluate_grasps`` holds for ``grasps`` grasps of ``contacts`` contacts.

    Per grasp: the grasp maps (6 x k d), the primitive wrenches and their scaled copy
    (2 x 6 x k g, g = 2 edges for soft fingers), the tangent frames and adjoints
    (k x (9 + 36 + 6 d)) and the inputs (2 x k x 3), all float64 (8 bytes).
    """
    g = 2 * edges
    per_grasp = 8 * (6 * contacts * dim + 12 * contacts * g + contacts * (45 + 6 * dim + 6))
    return int(grasps) * per_grasp


#: Largest memory [bytes] a sweep may hold (2 GiB, as a batch evaluation): a sweep keeps
#: its result arrays and configurations for all N, and one chunk's intermediates (see
#: :func:`sweep_bytes`); larger sweeps (``statics.sweep``, ``statics sweep --samples``,
#: a trajectory's rows) are refused before any work: sweep them in parts.
MAX_SWEEP_BYTES = 2 * 1024**3

#: Bytes of intermediates per configuration of a running chunk, an upper estimate per
#: velocity coordinate and force component (torque maps, forces, capacity LPs): about
#: 30 kB were measured per configuration of ur5_allegro (22 joints, 4 soft fingers).
SWEEP_WORK_BYTES = 128

#: Largest number of chunks of one batch (sweep or grasp evaluation): each is a task (on
#: a cluster a millisecond or so of scheduling) with its slice and size kept until the end;
#: 10 million tasks would spend hours in overhead alone. Use larger chunks.
MAX_CHUNKS = 10_000_000

#: Bytes kept per chunk of a batch until it ends (its slice, its size, its task).
CHUNK_BYTES = 200

#: Bytes of the object placement kept per configuration with ``replace_each`` (a
#: ``HeldObject`` with its contacts: about 7 kB were measured with four fingertips).
SWEEP_PLACEMENT_BYTES = 2_500

#: Largest input file [bytes] read whole into memory (a trajectory's CSV or NPY, an NPZ
#: of grasps): 1 GiB of float64 NPY is 6 million configurations of 22 joints, more than
#: a sweep holds within :data:`MAX_SWEEP_BYTES`; split larger files.
MAX_INPUT_FILE_BYTES = 1024**3

#: Largest number of local Dask workers per CPU core of this machine: a worker is a
#: process of one thread with its own Python, numpy, Pinocchio and robot (a few hundred
#: MB); beyond the cores they only share them (two per core leaves room for workers
#: that wait), and thousands would exhaust the memory while they start.
MAX_WORKERS_PER_CORE = 2

#: Default time [s] to wait for a Dask scheduler to connect, to answer and to have a
#: worker: one on a working network answers within milliseconds, a loaded one within
#: seconds; without a bound a scheduler that accepts and never answers hangs forever.
DEFAULT_SCHEDULER_TIMEOUT = 10.0
#: Largest time-out [s] for a Dask scheduler (one hour).
MAX_SCHEDULER_TIMEOUT = 3600.0


def sweep_bytes(
    configurations: int,
    nq: int,
    nv: int,
    contacts: int,
    dim: int,
    chunk_size: int,
    replace_each: bool = False,
) -> int:
    """Bytes a sweep of ``configurations`` holds: per configuration its row of ``Q`` (nq)
    and its results (status, utilisation and binding joints (nv), margin, capacity,
    friction use and binding contacts (k), object pose: ``118 + 9 nv + 9 k``), the
    placement with ``replace_each``; and for the configurations of one chunk the
    intermediates (:data:`SWEEP_WORK_BYTES` per joint and force component); and
    :data:`CHUNK_BYTES` per chunk."""
    n, m, size = int(configurations), int(contacts) * int(dim), int(chunk_size)
    row = 8 * int(nq) + 118 + 9 * int(nv) + 9 * int(contacts)
    if replace_each:
        row += SWEEP_PLACEMENT_BYTES * int(contacts)
    work = SWEEP_WORK_BYTES * int(nv) * (m + 1)
    return n * row + min(n, size) * work + -(-n // size) * CHUNK_BYTES


def evaluation_bytes(grasps: int, chunk_size: int) -> int:
    """Bytes the gathered results of a chunked grasp evaluation hold for ``grasps`` grasps:
    per grasp its verdict, status code and status, epsilon, sigma_min, isotropy and
    length (50), and :data:`CHUNK_BYTES` per chunk."""
    return 50 * int(grasps) + -(-int(grasps) // int(chunk_size)) * CHUNK_BYTES


def max_workers() -> int:
    """The most local Dask workers: :data:`MAX_WORKERS_PER_CORE` per core this process
    may run on."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        cores = os.cpu_count() or 1
    return MAX_WORKERS_PER_CORE * max(cores, 1)
