"""One way for a benchmark to wrap a public function or method while it measures.

``with patched(owner, name, wrap):`` replaces ``owner.name`` by ``wrap(original)`` while
inside and puts the original back on the way out, even when the body raises. The
benchmarks wrap public seams only (public classes and functions of ``statics``,
``piqp``, ``pinocchio``, numpy's and scipy's LAPACK), to record the calls a workload
makes or to answer one from a stored result.
"""

from __future__ import annotations

import contextlib
import functools
from collections.abc import Callable, Iterator, Sequence
from typing import Any

Wrap = Callable[[Any], Any]


@contextlib.contextmanager
def patched(owner: Any, name: str, wrap: Wrap) -> Iterator[Any]:
    """``owner.name`` is ``wrap(original)`` while inside; yields the original.

    An attribute that ``owner`` inherited (a method of a base class) is removed from
    ``owner`` again afterwards rather than copied onto it.
    """
    original = getattr(owner, name)
    own = not isinstance(owner, type) or name in vars(owner)
    setattr(owner, name, wrap(original))
    try:
        yield original
    finally:
        if own:
            setattr(owner, name, original)
        else:
            delattr(owner, name)


@contextlib.contextmanager
def patched_all(
    targets: Sequence[tuple[Any, str]], wrap: Callable[[str, Any], Any]
) -> Iterator[None]:
    """Every ``owner.name`` of ``targets`` is ``wrap(name, original)`` while inside."""
    with contextlib.ExitStack() as stack:
        for owner, name in targets:
            stack.enter_context(patched(owner, name, functools.partial(wrap, name)))
        yield
