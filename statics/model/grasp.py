"""The grasp: a set of contacts on one object, and its grasp map ``G``.

``G = [G_1 ... G_k]`` (6 x m, ``m = sum d_i``) maps the stacked contact
forces ``f`` to the object wrench they produce, in the object frame:
``F_o = G f`` (Murray, Li and Sastry 1994, section 5.2). Equilibrium against an
external object wrench ``w_ext`` is ``G f = -w_ext``.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from statics.exceptions import EmptyContactSetError, InvalidValueError, ShapeError
from statics.model.cones import (
    DEFAULT_EDGES,
    ConeApproximation,
    PolyhedralCone,
    exact_cone,
    polyhedral_cone,
)
from statics.model.contacts import Contact, ContactModel
from statics.model.rank import rank_from_singular_values
from statics.validation import as_array, as_float_array, as_real, as_se3


def _read_only(array: np.ndarray) -> np.ndarray:
    array.flags.writeable = False
    return array


class Grasp:
    """A set of contacts on one object (object frame o).

    Args:
        contacts: the contacts, each with its pose ``oMc`` in the object frame.
    """

    def __init__(self, contacts: Sequence[Contact]) -> None:
        if isinstance(contacts, (str, bytes, Contact)) or not hasattr(contacts, "__iter__"):
            raise InvalidValueError("contacts", contacts, "a sequence of statics.Contact")
        contacts = tuple(contacts)
        if not contacts:
            raise EmptyContactSetError()
        for i, c in enumerate(contacts):
            if not isinstance(c, Contact):
                raise InvalidValueError(f"contacts[{i}]", c, "a statics.Contact")
        self._contacts = contacts
        offsets = list(itertools.accumulate((c.dim for c in contacts), initial=0))
        self._slices = tuple(slice(a, b) for a, b in itertools.pairwise(offsets))
        self._G = _read_only(np.hstack([c.grasp_block for c in contacts]))
        self._blocks: dict[tuple[int, ConeApproximation], tuple[np.ndarray, np.ndarray]] = {}
        self._primitive: dict[tuple[int, ConeApproximation], np.ndarray] = {}
        self._cones: dict[tuple[int, ConeApproximation], tuple[PolyhedralCone, ...]] = {}

    @classmethod
    def from_points_normals(
        cls,
        points: npt.ArrayLike,
        normals: npt.ArrayLike,
        model: ContactModel | str = ContactModel.POINT,
        mu: float = 0.5,
        gamma: float = 0.0,
    ) -> Grasp:
        """Grasp from contact points ``(k, 3)`` [m] and inward normals ``(k, 3)``."""
        points = as_array("points", np.atleast_2d(as_float_array("points", points)), (None, 3))
        normals = as_array("normals", np.atleast_2d(as_float_array("normals", normals)), (None, 3))
        if len(points) != len(normals):
            raise ShapeError("normals", normals.shape, f"({len(points)}, 3), one per point")
        return cls(
            [
                Contact.from_point_normal(p, n, model=model, mu=mu, gamma=gamma)
                for p, n in zip(points, normals, strict=True)
            ]
        )

    def __repr__(self) -> str:
        models = ", ".join(c.model.value for c in self._contacts)
        return f"Grasp({len(self._contacts)} contacts: {models})"

    def __len__(self) -> int:
        return len(self._contacts)

    @property
    def contacts(self) -> tuple[Contact, ...]:
        """The contacts, in the order of the columns of ``G``."""
        return self._contacts

    @property
    def slices(self) -> tuple[slice, ...]:
        """Column slice of each contact in ``G`` (and its entries in ``f``)."""
        return self._slices

    @property
    def dim(self) -> int:
        """m, the total number of contact-force components."""
        return self._G.shape[1]

    def grasp_map(self) -> np.ndarray:
        """Grasp map ``G`` (6 x m, read-only), object frame."""
        return self._G

    def split(self, f: npt.ArrayLike) -> list[np.ndarray]:
        """Per-contact pieces of a stacked force vector ``f (m,)``."""
        f = as_array("f", f, (self.dim,))
        return [f[s] for s in self._slices]

    def cones(
        self,
        edges: int = DEFAULT_EDGES,
        approximation: ConeApproximation | str = ConeApproximation.INNER,
    ) -> tuple[PolyhedralCone, ...]:
        """The polyhedral cone of each contact (built once per (edges, approximation))."""
        key = (edges, ConeApproximation.parse(approximation))
        if key not in self._cones:
            by_friction: dict[tuple[ContactModel, float, float], PolyhedralCone] = {}
            for c in self._contacts:  # contacts of the same friction share one cone
                friction = (c.model, c.mu, c.gamma)
                if friction not in by_friction:
                    by_friction[friction] = polyhedral_cone(*friction, *key)
            self._cones[key] = tuple(by_friction[(c.model, c.mu, c.gamma)] for c in self._contacts)
        return self._cones[key]

    def exact_cones(self) -> tuple[np.ndarray, tuple[np.ndarray, ...]]:
        """The grasp's exact cones as conic rows of the stacked forces ``f`` (m,): the
        rows ``N`` (p, m) of ``N f >= 0`` and the blocks ``M_i`` (k_i, m) of ``M_i f`` in
        second-order cones (:func:`statics.model.cones.exact_cone`, each contact's rows at
        its columns)."""
        m = self.dim
        nonneg, second = [], []
        for c, s in zip(self._contacts, self._slices):
            cone = exact_cone(c.model, c.mu, c.gamma)
            rows = np.zeros((len(cone.nonneg), m))
            rows[:, s] = cone.nonneg
            nonneg.append(rows)
            for M in cone.second_order:
                block = np.zeros((len(M), m))
                block[:, s] = M
                second.append(block)
        return np.vstack([np.zeros((0, m)), *nonneg]), tuple(second)

    def span_matrix(
        self,
        edges: int = DEFAULT_EDGES,
        approximation: ConeApproximation | str = ConeApproximation.INNER,
    ) -> np.ndarray:
        """Block-diagonal generators ``F`` (m x g): grasp forces are ``f = F a``, ``a >= 0``."""
        return self._polyhedral_blocks(edges, approximation)[0]

    def face_matrix(
        self,
        edges: int = DEFAULT_EDGES,
        approximation: ConeApproximation | str = ConeApproximation.INNER,
    ) -> np.ndarray:
        """Block-diagonal faces ``H`` (h x m): the grasp's forces satisfy ``H f <= 0``."""
        return self._polyhedral_blocks(edges, approximation)[1]

    def primitive_wrenches(
        self,
        edges: int = DEFAULT_EDGES,
        approximation: ConeApproximation | str = ConeApproximation.INNER,
    ) -> np.ndarray:
        """Object wrenches of the cone edges, ``G F`` (6 x g), unit normal force each."""
        key = (edges, ConeApproximation.parse(approximation))
        if key not in self._primitive:
            self._primitive[key] = _read_only(self._G @ self._polyhedral_blocks(*key)[0])
        return self._primitive[key]

    def _polyhedral_blocks(
        self, edges: int, approximation: ConeApproximation | str
    ) -> tuple[np.ndarray, np.ndarray]:
        """Span and faces, built once per (edges, approximation)."""
        key = (edges, ConeApproximation.parse(approximation))
        if key not in self._blocks:
            cones = self.cones(*key)
            span = _read_only(_block_diag([c.span for c in cones]))
            self._blocks[key] = (span, _read_only(_block_diag([c.faces for c in cones])))
        return self._blocks[key]

    def rank(self) -> int:
        """Rank of ``G`` (6 for a grasp that can resist every wrench direction)."""
        return self.dim - self.internal_force_basis().shape[1]

    def internal_force_basis(self) -> np.ndarray:
        """Orthonormal basis (m x (m - rank G)) of the internal forces, the null space of ``G``."""
        _, s, Vt = np.linalg.svd(self._G)
        rank = rank_from_singular_values(s)
        return _read_only(Vt[rank:].T.copy())

    def expressed_in(self, oMn: pin.SE3) -> Grasp:
        """The same grasp with its contacts given in a new object frame n (``oMn``: n in o).

        Its grasp map is ``Ad*(nMo) G``.
        """
        oMn = as_se3("oMn", oMn)
        return Grasp([c.expressed_in(oMn) for c in self._contacts])


def box_grasp(r: float = 1.0, mu: float = 0.5, gamma: float = 0.1) -> Grasp:
    """Two soft fingers on opposite faces of a cube of side ``2 r`` [m], a worked grasp-map example.

    Contact 1 at ``[0, -r, 0]`` with ``R = [[0, 1, 0], [0, 0, 1], [1, 0, 0]]``, contact 2
    at ``[0, r, 0]`` with ``R = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]`` (z axes inward).
    """
    r = as_real("r", r, "a finite half-side > 0 [m]")
    if r <= 0.0:
        raise InvalidValueError("r", r, "a finite half-side > 0 [m]")
    R1 = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    R2 = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
    soft = ContactModel.SOFT_FINGER
    return Grasp(
        [
            Contact(pin.SE3(R1, np.array([0.0, -r, 0.0])), soft, mu, gamma, "finger 1"),
            Contact(pin.SE3(R2, np.array([0.0, r, 0.0])), soft, mu, gamma, "finger 2"),
        ]
    )


def _block_diag(blocks: Sequence[np.ndarray]) -> np.ndarray:
    out = np.zeros((sum(b.shape[0] for b in blocks), sum(b.shape[1] for b in blocks)))
    r = c = 0
    for b in blocks:
        out[r : r + b.shape[0], c : c + b.shape[1]] = b
        r, c = r + b.shape[0], c + b.shape[1]
    return out
