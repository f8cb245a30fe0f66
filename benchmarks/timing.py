"""Timing and answer checks shared by the benchmarks.

Every method is first run once on every checked input and its answers
compared with the reference (within a stated tolerance); only then is it
timed: warm-up calls, then repeated calls that cycle through the inputs,
keeping each call's wall time. The methods compared in one table are timed
in interleaved rounds, so that load from other processes on the machine
falls on all of them alike and their ratios stay meaningful. Medians, minima
and maxima come from the per-call times.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

#: What methods run on: a list of problems, or an array whose rows are.
Inputs = Sequence[Any] | np.ndarray


class AnswerMismatch(AssertionError):
    """A method's answer differs from the reference by more than the tolerance."""


@dataclass(frozen=True)
class Repeats:
    """How long to time each method.

    Attributes:
        warmup: untimed calls first.
        budget_s: wall time [s] spent timing each method (in total over the rounds).
        min_repeats, max_repeats: bounds on the number of timed calls.
        rounds: interleaved rounds the calls are split into.
    """

    warmup: int = 20
    budget_s: float = 1.0
    min_repeats: int = 10
    max_repeats: int = 3000
    rounds: int = 10


#: Settings of the full run and of the quick (CI) run.
FULL = Repeats()
QUICK = Repeats(warmup=2, budget_s=0.02, min_repeats=3, max_repeats=50, rounds=1)


@dataclass(frozen=True)
class Timing:
    """Per-call wall times [s] of one method."""

    median: float
    min: float
    max: float
    total: float
    repeats: int

    @classmethod
    def of(cls, times: Sequence[float]) -> Timing:
        """Statistics of the per-call times."""
        ordered = sorted(times)
        n = len(ordered)
        median = 0.5 * (ordered[(n - 1) // 2] + ordered[n // 2])
        return cls(median, ordered[0], ordered[-1], math.fsum(ordered), n)

    def as_dict(self) -> dict[str, float]:
        """JSON-ready fields."""
        return asdict(self)


@dataclass(frozen=True)
class Method:
    """One way to compute the benchmark's answer.

    Attributes:
        name: label in the tables.
        run: computes the answer for one input.
        error: disagreement of an answer with the reference for input ``i``
            (0 = identical); it must not exceed the benchmark's tolerance.
    """

    name: str
    run: Callable[[Any], Any]
    error: Callable[[Any, int], float]


@dataclass(frozen=True)
class Measured:
    """A method's timing and the largest disagreement of its checked answers."""

    name: str
    timing: Timing
    error: float


def check(method: Method, inputs: Inputs, tolerance: float, label: str = "") -> float:
    """Run ``method`` on every input; its largest error, or :class:`AnswerMismatch`
    (its message starts with ``label``, the problem's name)."""
    errors = [method.error(method.run(x), i) for i, x in enumerate(inputs)]
    worst = max(range(len(errors)), key=errors.__getitem__)
    if not errors[worst] <= tolerance:
        raise AnswerMismatch(
            f"{label}{method.name}: error {errors[worst]:.2e} > tolerance {tolerance:.1e} "
            f"on input {worst}"
        )
    return errors[worst]


def timed_calls(
    fn: Callable[[Any], Any],
    inputs: Inputs,
    times: list[float],
    budget_s: float,
    min_calls: int,
    max_calls: int,
) -> None:
    """Append the wall times of ``fn`` calls on the next inputs (continuing where the
    times so far stopped) until ``budget_s`` is spent, at least ``min_calls`` and at most
    ``max_calls`` calls."""
    clock = time.perf_counter
    deadline = clock() + budget_s
    for calls in range(max_calls):
        if calls >= min_calls and clock() > deadline:
            return
        x = inputs[len(times) % len(inputs)]
        start = clock()
        fn(x)
        times.append(clock() - start)


def time_interleaved(methods: Sequence[Method], inputs: Inputs, repeats: Repeats) -> list[Timing]:
    """Warm up, then time the methods in interleaved rounds; each round continues
    through the inputs where the method's previous round stopped."""
    for method in methods:
        for i in range(repeats.warmup):
            method.run(inputs[i % len(inputs)])
    times: list[list[float]] = [[] for _ in methods]
    per_round = repeats.budget_s / repeats.rounds
    min_calls = -(-repeats.min_repeats // repeats.rounds)
    max_calls = repeats.max_repeats // repeats.rounds
    for _ in range(repeats.rounds):
        for method, record in zip(methods, times):
            timed_calls(method.run, inputs, record, per_round, min_calls, max_calls)
    return [Timing.of(t) for t in times]


def time_methods(
    methods: Sequence[Method],
    inputs: Inputs,
    tolerance: float | Sequence[float],
    repeats: Repeats,
    label: str = "",
) -> list[Measured]:
    """Check every method on every input (within ``tolerance``, or each within its own),
    then time them (``label`` names the problem)."""
    tolerances = [tolerance] * len(methods) if isinstance(tolerance, float) else tolerance
    errors = [check(m, inputs, t, label) for m, t in zip(methods, tolerances, strict=True)]
    timings = time_interleaved(methods, inputs, repeats)
    return [Measured(m.name, t, e) for m, t, e in zip(methods, timings, errors)]


def once_each(count: int, rounds: int) -> Repeats:
    """Exactly one call per input (``count`` inputs), in ``rounds`` interleaved chunks."""
    if count % rounds:
        raise ValueError(f"{count} inputs do not split into {rounds} equal rounds")
    return Repeats(warmup=0, budget_s=0.0, min_repeats=count, max_repeats=count, rounds=rounds)
