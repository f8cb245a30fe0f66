"""One certified re-solve loop for a family of problems whose optimal sets recur.

A *family* is N problems of one shape together with a cache of *sets* learned
from a solver's optima: the optimal active sets of QPs that differ in their
right-hand side (:class:`statics.solvers.ActiveSetCache`) or the optimal
vertices of LPs of one shape (:class:`statics.solvers.VertexCache`). A set
*certifies* a problem when the optimality conditions of its candidate hold
there (each cache's own certificate), and the certified candidate is then the
problem's unique optimum. :func:`solve_certified` is the loop both caches
share, reaching them through :class:`CertifiedFamily`:

1. in chunks of :data:`CHUNK` problems, the kept sets are tried first;
2. each remaining problem, in order, goes to the solver; its optimum teaches
   the cache its set, which is tried (*probed*) on the chunk's remaining
   problems after every solve while such probes certify something;
3. after a probe that certified nothing the solves between probes grow by
   :data:`FIRST_PROBE_GROWTH` until the family's first hit, by
   :data:`PROBE_GROWTH` after it, up to :data:`MAX_PROBE_INTERVAL`; a probe
   that certifies something brings them back to one.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol, TypeVar

import numpy as np

#: Problems per chunk: the kept sets are tried on a chunk at once, and a probe on the
#: chunk's remaining problems (which bounds the size of the arrays of both).
CHUNK = 4096
#: Most solves between two probes (so that a family where every problem has its own set,
#: such as random wrenches on many contacts, spends little of its time in failed probes).
MAX_PROBE_INTERVAL = 256
#: Growth of the solves between probes after one that certified nothing, until a probe
#: first certifies something (the family may have no recurring sets).
FIRST_PROBE_GROWTH = 4
#: That growth once a probe has certified something (the family's sets recur: keep trying
#: them often).
PROBE_GROWTH = 2

_Set = TypeVar("_Set")
_Optimum = TypeVar("_Optimum", contravariant=True)
_S = TypeVar("_S")
_O = TypeVar("_O")


class CertifiedFamily(Protocol[_Set, _Optimum]):
    """N problems of one family and the cache of sets that may certify their optima.

    Problems are named by their index (0 to N - 1); every optimum returned is the
    unique optimum of its problem, certified by the cache's own conditions.
    """

    @property
    def dim(self) -> int:
        """n, the number of unknowns of every problem."""
        ...

    def certify_kept(self, index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The kept sets tried on the problems ``index`` (count,): a mask over ``index``
        of the certified ones and their optima (certified, n)."""
        ...

    def learn(self, i: int, optimum: _Optimum) -> tuple[_Set, np.ndarray | None] | None:
        """The set of the solver's ``optimum`` of problem ``i`` (kept, where the cache
        keeps sets) and, where it certifies problem ``i``, that problem's certified
        optimum (n,) (else None); None when the optimum gives no set to try."""
        ...

    def certify(self, learned: _Set, index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The set ``learned`` tried on the problems ``index`` (count,): a mask over
        ``index`` of the certified ones and their optima (certified, n)."""
        ...


class _Probes:
    """When a learned set is tried on the remaining problems (the module's schedule)."""

    def __init__(self) -> None:
        self.interval, self.since, self.growth = 1, 0, FIRST_PROBE_GROWTH

    def due(self) -> bool:
        """Count one solve; whether a probe is due after it."""
        self.since += 1
        return self.since >= self.interval

    def probed(self, hit: bool) -> None:
        """A probe ran; ``hit``: whether it certified something."""
        if hit:
            self.interval, self.growth = 1, PROBE_GROWTH
        else:
            self.interval = min(self.growth * self.interval, MAX_PROBE_INTERVAL)
        self.since = 0


def solve_certified(
    family: CertifiedFamily[_S, _O],
    count: int,
    solve_one: Callable[[int], _O | None],
    polish: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """Solve the ``count`` problems of ``family`` (the module's loop): certified by its
    kept sets, else by ``solve_one(i)`` (the solver, which records its own answer and
    returns its optimum, or None without one), whose set is learned and probed.

    ``polish``: every solver optimum is learned, and where its set certifies its own
    problem that certified optimum replaces the solver's (else a set is learned only when
    a probe is due, and the solver's answers stay). Returns the certified mask (count,)
    and the certified optima (count, n) (zero rows where the answer is the solver's)."""
    certified = np.zeros(count, dtype=bool)
    X = np.zeros((count, family.dim))
    probes = _Probes()
    for start in range(0, count, CHUNK):
        pending = np.arange(start, min(count, start + CHUNK))
        ok, x = family.certify_kept(pending)
        certified[pending[ok]], X[pending[ok]] = True, x
        pending = pending[~ok]
        while pending.size:
            i, pending = int(pending[0]), pending[1:]
            optimum = solve_one(i)
            probe = probes.due() and pending.size > 0
            if optimum is None or not (polish or probe):
                continue
            learned = family.learn(i, optimum)
            if learned is None:
                continue
            found, own = learned
            if polish and own is not None:
                certified[i], X[i] = True, own
            if probe:
                ok, x = family.certify(found, pending)
                certified[pending[ok]], X[pending[ok]] = True, x
                pending = pending[~ok]
                probes.probed(bool(ok.any()))
    return certified, X
