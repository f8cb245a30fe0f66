"""The inputs of the torque budget's JSON document (``docs/budget-json.md``), both ways.

:func:`inputs_document` writes the ``inputs`` of a budget (the robot's name, q, the
object with its contacts, and every option); :func:`read_inputs` reads them back,
so that ``torque_budget(robots.load(r.robot), r.q, r.held, r.options)`` with
``r = read_inputs(document["inputs"])`` reproduces the budget.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from statics.exceptions import InvalidValueError
from statics.manipulator.budget.options import BudgetOptions
from statics.types import FingerContact, HeldObject
from statics.validation import as_array, check_instance, read_only

#: Name and version of the JSON document of :meth:`statics.TorqueBudget.to_dict`.
BUDGET_SCHEMA = "grasp-statics.budget/2"


def inputs_document(
    robot: str, q: np.ndarray, held: HeldObject, options: BudgetOptions
) -> dict[str, Any]:
    """The document's ``inputs``: ``robot``, ``q``, ``object`` and the options' values."""
    return {
        "robot": robot,
        "q": q.tolist(),
        "object": {
            "description": held.description,
            "attached": held.attached,
            "wMo": held.wMo.homogeneous.tolist(),
            "contacts": [
                {
                    "name": c.name,
                    "frame": c.frame,
                    "frame_id": c.frame_id,
                    "fMc": c.fMc.homogeneous.tolist(),
                }
                for c in held.contacts
            ],
        },
        **options.to_dict(),
    }


@dataclass(frozen=True, eq=False)
class BudgetInputs:
    """What a budget document's ``inputs`` hold: the robot's name, q (read-only), the
    object and the options."""

    robot: str
    q: np.ndarray
    held: HeldObject
    options: BudgetOptions


def read_inputs(inputs: Mapping[str, Any]) -> BudgetInputs:
    """The inputs of :func:`inputs_document` (a budget document's ``inputs``).

    Raises:
        InvalidValueError: a missing or ill-typed entry; ShapeError, NonFiniteError,
            InvalidRotationError: a bad array or pose; UnknownNameError: an unknown key.
    """
    check_instance("inputs", inputs, Mapping, "a budget document's 'inputs' (a mapping)")
    for key in ("robot", "q", "object"):
        if key not in inputs:
            raise InvalidValueError(f"inputs[{key!r}]", None, "present (a budget document)")
    obj = check_instance("inputs['object']", inputs["object"], Mapping, "a mapping")
    contacts = tuple(
        FingerContact(
            frame=c["frame"],
            frame_id=c["frame_id"],
            fMc=_pose(f"contacts[{i}].fMc", c["fMc"]),
            name=c["name"],
        )
        for i, c in enumerate(obj.get("contacts", ()))
    )
    held = HeldObject(
        _pose("object.wMo", obj["wMo"]),
        contacts,
        obj.get("description", ""),
        obj.get("attached", False),
    )
    robot = check_instance("inputs['robot']", inputs["robot"], str, "a robot name")
    q = read_only(as_array("inputs['q']", inputs["q"], (None,)))
    return BudgetInputs(robot, q, held, BudgetOptions.from_dict(inputs))


def _pose(name: str, homogeneous: npt.ArrayLike) -> pin.SE3:
    H = as_array(name, homogeneous, (4, 4))
    return pin.SE3(H[:3, :3], H[:3, 3])
