"""Recording the Pinocchio, PIQP and LAPACK calls a workload makes, and replaying them bare.

While inside :func:`recording`, each function or method of the given ``(owner, name)``
pairs is wrapped (:func:`benchmarks.patching.patched`) so that every call is kept with
copies of its array arguments and of its array output. :func:`replay` makes the same
calls again, on the same objects (PIQP's solvers, Pinocchio's data): their bare cost,
the floor of the work itself. :func:`replay_error` checks that a replay reproduces the
recorded outputs.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
import piqp
import scipy.linalg.lapack

from benchmarks.patching import patched_all

#: Pinocchio's calls in the budget's kinematics: (owner, attribute).
PINOCCHIO_CALLS = [
    (pin.Model, "createData"),
    *(
        (pin, name)
        for name in (
            "framesForwardKinematics",
            "computeJointJacobians",
            "updateFramePlacements",
            "getFrameJacobian",
            "computeGeneralizedGravity",
        )
    ),
    *(
        (pin.SE3, name)
        for name in ("__mul__", "act", "actInv", "inverse", "toActionMatrix", "toDualActionMatrix")
    ),
]
#: PIQP's calls: set-up, update and solve of both interfaces.
PIQP_CALLS = [
    (solver, name)
    for solver in (piqp.DenseSolver, piqp.SparseSolver)
    for name in ("setup", "update", "solve")
]
#: The LAPACK calls of the library's certificates (its stacked solves, its ``dgesv`` and
#: pivoted QR).
LAPACK_CALLS = [(np.linalg, "solve"), *((scipy.linalg.lapack, f) for f in ("dgesv", "dgeqp3"))]


@dataclass(frozen=True)
class Call:
    """One recorded call: the function, its arguments (arrays copied), its array output
    (None if none) and whether it raised (a singular system)."""

    name: str
    fn: Callable[..., Any]
    args: tuple[Any, ...]
    kwargs: dict[str, Any]
    output: np.ndarray | None
    raised: bool


def array_output(result: Any) -> np.ndarray | None:
    """A copy of an array result, or of the first of a tuple (LAPACK's factors); PIQP's
    solutions are read from its solvers instead."""
    if isinstance(result, tuple) and result:
        result = result[0]
    return result.copy() if isinstance(result, np.ndarray) else None


def copied(value: Any) -> Any:
    """A copy of an array argument (the caller may reuse its buffer), else the value."""
    return value.copy() if isinstance(value, np.ndarray) else value


@contextlib.contextmanager
def recording(targets: Sequence[tuple[Any, str]]) -> Iterator[list[Call]]:
    """Record every call of the ``(owner, attribute)`` functions or methods while inside."""
    calls: list[Call] = []

    def recorder(name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        def record(*args: Any, **kwargs: Any) -> Any:
            kept = tuple(copied(a) for a in args), {k: copied(v) for k, v in kwargs.items()}
            try:
                result = fn(*args, **kwargs)
            except np.linalg.LinAlgError:
                calls.append(Call(name, fn, *kept, None, True))
                raise
            calls.append(Call(name, fn, *kept, array_output(result), False))
            return result

        return record

    with patched_all(targets, recorder):
        yield calls


def replay(calls: Sequence[Call]) -> None:
    """Make the recorded calls again, with the same arguments."""
    for call in calls:
        if call.raised:
            with contextlib.suppress(np.linalg.LinAlgError):
                call.fn(*call.args, **call.kwargs)
        else:
            call.fn(*call.args, **call.kwargs)


def piqp_solvers(calls: Sequence[Call]) -> list[Any]:
    """The PIQP solver objects of the recorded calls, in order of first use."""
    kinds = (piqp.DenseSolver, piqp.SparseSolver)
    solves = [c.args[0] for c in calls if c.name == "solve" and isinstance(c.args[0], kinds)]
    return list(dict.fromkeys(solves))


def replay_error(calls: Sequence[Call], solutions: Sequence[np.ndarray] = ()) -> float:
    """Replay, then the largest difference from the recorded outputs and from the PIQP
    solutions ``solutions`` (those of :func:`piqp_solvers` after the recorded calls)."""
    errors = [0.0]
    for call in calls:
        if call.raised:
            with contextlib.suppress(np.linalg.LinAlgError):
                call.fn(*call.args, **call.kwargs)
            continue
        output = array_output(call.fn(*call.args, **call.kwargs))
        if call.output is not None and output is not None:
            errors.append(float(np.max(np.abs(output - call.output), initial=0.0)))
    for solver, x in zip(piqp_solvers(calls), solutions):
        errors.append(float(np.max(np.abs(solver.result.x - x))))
    return max(errors)
