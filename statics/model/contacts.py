"""Contact models, contact frames and a contact's block of the grasp map.

A contact frame c has its origin at the contact point and its z axis along the
surface normal pointing INTO the object (the direction the finger pushes).
The contact force ``f`` is what the finger applies ON the object, expressed
in c, in the model's basis ``B`` (6 x d): the wrench it applies is
``F_c = B f`` and, in the object frame, ``F_o = G_i f`` with
``G_i = Ad*(oMc) B`` (Murray, Li and Sastry 1994, section 5.2).

============== ===== ==============================
model          d     f
============== ===== ==============================
frictionless   1     ``[f_z]``
point          3     ``[f_x, f_y, f_z]``
soft           4     ``[f_x, f_y, f_z, m_z]``
soft_elliptic  4     ``[f_x, f_y, f_z, m_z]``
============== ===== ==============================

``soft`` bounds friction and torsion separately (Murray, Li and Sastry 1994,
section 5.2); ``soft_elliptic`` couples them in one elliptic cone (see
:mod:`statics.model.cones`).
"""

from __future__ import annotations

from dataclasses import field

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from statics.choices import Choice
from statics.exceptions import InvalidValueError, NonFiniteError, ShapeError
from statics.limits import MAX_FRICTION_COEFFICIENT, MIN_FRICTION_COEFFICIENT
from statics.validation import (
    PoseField,
    as_array,
    as_float_array,
    as_real,
    as_se3,
    frozen_dataclass,
)

#: Smallest accepted length of a user normal vector.
NORMAL_TOLERANCE = 1e-12
_EYE3 = np.eye(3)


class ContactModel(Choice):
    """Contact model; the value is its string alias."""

    FRICTIONLESS = "frictionless"
    POINT = "point"
    SOFT_FINGER = "soft"
    SOFT_FINGER_ELLIPTIC = "soft_elliptic"
    RIGID = "rigid"  # a bolted attachment: any 6-D wrench, no friction cone

    @property
    def has_torsion(self) -> bool:
        """Whether ``f`` carries a torsion ``m_z`` limited by torsional friction (the
        soft-finger models)."""
        return self in (ContactModel.SOFT_FINGER, ContactModel.SOFT_FINGER_ELLIPTIC)

    @property
    def has_cone(self) -> bool:
        """Whether the contact's force is limited by a friction cone (not ``rigid``)."""
        return self is not ContactModel.RIGID

    @property
    def dim(self) -> int:
        """Number of force components d (1, 3 or 4)."""
        return len(_BASIS_COLUMNS[self])

    @property
    def basis(self) -> np.ndarray:
        """Contact basis ``B`` (6 x d, read-only): columns of the 6x6 identity."""
        return _BASES[self]

    @property
    def normal_index(self) -> int:
        """Index of ``f_z`` in ``f``."""
        return _BASIS_COLUMNS[self].index(2)


_BASIS_COLUMNS = {
    ContactModel.FRICTIONLESS: [2],
    ContactModel.POINT: [0, 1, 2],
    ContactModel.SOFT_FINGER: [0, 1, 2, 5],
    ContactModel.SOFT_FINGER_ELLIPTIC: [0, 1, 2, 5],
    ContactModel.RIGID: [0, 1, 2, 3, 4, 5],
}


def _read_only_columns(columns: list[int]) -> np.ndarray:
    basis = np.eye(6)[:, columns]
    basis.flags.writeable = False
    return basis


_BASES = {model: _read_only_columns(columns) for model, columns in _BASIS_COLUMNS.items()}


def check_friction(model: ContactModel, mu: float, gamma: float) -> tuple[float, float]:
    """Validate friction coefficients for a model; return them as floats.

    ``mu`` (dimensionless) must be >= 0, and > 0 for point and soft contacts;
    ``gamma`` [m] (torsional friction, torque per unit normal force) must be
    >= 0, and > 0 for both soft-finger models. Non-zero values lie in
    [:data:`~statics.limits.MIN_FRICTION_COEFFICIENT`,
    :data:`~statics.limits.MAX_FRICTION_COEFFICIENT`] (see :mod:`statics.limits`).
    """
    span = f"0 or in [{MIN_FRICTION_COEFFICIENT:g}, {MAX_FRICTION_COEFFICIENT:g}]"
    mu = as_real("mu", mu, f"a real friction coefficient, {span}")
    gamma = as_real("gamma", gamma, f"a real torsional coefficient [m], {span}")
    for name, value in (("mu", mu), ("gamma", gamma)):
        if value != 0.0 and not MIN_FRICTION_COEFFICIENT <= value <= MAX_FRICTION_COEFFICIENT:
            raise InvalidValueError(name, value, f"{span} (cone faces hold 1 / {name})")
    if model is ContactModel.RIGID:
        return mu, gamma  # no cone: the coefficients are not used
    if model is not ContactModel.FRICTIONLESS and mu == 0.0:
        raise InvalidValueError("mu", mu, f"mu > 0 for {model.value!r}; use 'frictionless'")
    if model.has_torsion and gamma == 0.0:
        raise InvalidValueError("gamma", gamma, f"gamma > 0 [m] for {model.value!r}; use 'point'")
    return mu, gamma


def tangent_frames(normals: npt.ArrayLike) -> np.ndarray:
    """Rotations ``(..., 3, 3)`` whose z columns are the unit ``normals (..., 3)``.

    Deterministic: x is the world axis least aligned with the normal (the
    first such, on ties), made orthogonal to it and normalised; ``y = z x x``.

    Raises:
        InvalidValueError: a normal shorter than :data:`NORMAL_TOLERANCE`.
    """
    n = as_float_array("normals", normals)
    if n.shape[-1:] != (3,):
        raise ShapeError("normals", n.shape, "(..., 3)")
    if not np.all(np.isfinite(n)):
        raise NonFiniteError("normals", n)
    length = np.linalg.norm(n, axis=-1, keepdims=True)
    if np.any(length < NORMAL_TOLERANCE):
        first = tuple(int(i) for i in np.argwhere(length[..., 0] < NORMAL_TOLERANCE)[0])
        label = f"normals[{', '.join(map(str, first))}]" if first else "normal"
        raise InvalidValueError(label, n[first], "a non-zero vector")
    return unit_tangent_frames(n / length)


def unit_tangent_frames(z: np.ndarray) -> np.ndarray:
    """:func:`tangent_frames` of finite unit normals ``z`` (..., 3) the caller has just
    computed (no checks): x is the world axis ``e_j`` least aligned with z made
    orthogonal to it, ``x = (e_j - z_j z) / |e_j - z_j z|``, and ``y = z x x``."""
    seed_axis = _EYE3[np.argmin(np.abs(z), axis=-1)]
    x = seed_axis - np.sum(seed_axis * z, axis=-1, keepdims=True) * z
    x /= np.linalg.norm(x, axis=-1, keepdims=True)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=-1)


def _grasp_block(oMc: pin.SE3, model: ContactModel) -> np.ndarray:
    """``G_i = Ad*(oMc) B`` (6 x d), read-only."""
    G = oMc.toDualActionMatrix() @ model.basis
    G.flags.writeable = False
    return G


@frozen_dataclass()
class Contact:
    """One contact on the object.

    Attributes:
        oMc: pose of the contact frame in the object frame (z = inward normal).
        model: contact model (enum or alias ``"frictionless"``, ``"point"``, ``"soft"``,
            ``"soft_elliptic"``).
        mu: Coulomb friction coefficient [-]; ignored for frictionless contacts.
        gamma: torsional friction coefficient [m], ``|m_z| <= gamma f_z``; soft models only.
        name: optional label (e.g. the fingertip).
    """

    oMc: PoseField = PoseField()
    model: ContactModel = ContactModel.POINT
    mu: float = 0.5
    gamma: float = 0.0
    name: str | None = None
    _G: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.name is not None and not isinstance(self.name, str):
            raise InvalidValueError("name", self.name, "a string or None")
        model = ContactModel.parse(self.model)
        mu, gamma = check_friction(model, self.mu, self.gamma)
        object.__setattr__(self, "model", model)
        object.__setattr__(self, "mu", mu)
        object.__setattr__(self, "gamma", gamma)
        object.__setattr__(self, "_G", _grasp_block(self.oMc, model))

    @classmethod
    def from_point_normal(
        cls,
        point: npt.ArrayLike,
        normal: npt.ArrayLike,
        model: ContactModel | str = ContactModel.POINT,
        mu: float = 0.5,
        gamma: float = 0.0,
        name: str | None = None,
    ) -> Contact:
        """Contact at ``point`` [m] with inward ``normal`` (object frame).

        The tangent axes follow :func:`tangent_frames`.
        """
        p = as_array("point", point, (3,))
        n = as_array("normal", normal, (3,))
        R = tangent_frames(n)
        return cls(pin.SE3(R, p), ContactModel.parse(model), mu, gamma, name)

    @property
    def dim(self) -> int:
        """Number of force components d."""
        return self.model.dim

    @property
    def basis(self) -> np.ndarray:
        """Contact basis ``B`` (6 x d), in the contact frame."""
        return self.model.basis

    @property
    def point(self) -> np.ndarray:
        """Contact point in the object frame [m]."""
        return self.oMc.translation.copy()

    @property
    def normal(self) -> np.ndarray:
        """Unit inward normal in the object frame."""
        return self.oMc.rotation[:, 2].copy()

    @property
    def grasp_block(self) -> np.ndarray:
        """This contact's block of the grasp map, ``G_i = Ad*(oMc) B`` (6 x d, read-only)."""
        return self._G

    def expressed_in(self, oMn: pin.SE3) -> Contact:
        """The same contact with its pose given in frame n, where ``oMn`` is n in o."""
        nMc = as_se3("oMn", oMn).actInv(self.oMc)
        return Contact(nMc, self.model, self.mu, self.gamma, self.name)
