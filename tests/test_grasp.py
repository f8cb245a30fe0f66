"""Grasp map: the two-finger box grasp, frame changes, internal forces, stacked cones."""

import numpy as np
import pinocchio as pin
import pytest

import statics
from statics import Contact, ContactModel, Grasp, polyhedral_cone

SEED_G = np.array(
    [
        [0, 1, 0, 0, 1, 0, 0, 0],
        [0, 0, 1, 0, 0, 0, -1, 0],
        [1, 0, 0, 0, 0, 1, 0, 0],
        [-1, 0, 0, 0, 0, 1, 0, 0],
        [0, 0, 0, 1, 0, 0, 0, -1],
        [0, 1, 0, 0, -1, 0, 0, 0],
    ],
    dtype=float,
)


def box_grasp(r: float = 1.0) -> Grasp:
    R1 = np.array([[0, 1, 0], [0, 0, 1], [1, 0, 0]], dtype=float)
    R2 = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], dtype=float)
    c1 = Contact(pin.SE3(R1, np.array([0, -r, 0])), model="soft", mu=0.5, gamma=0.1)
    c2 = Contact(pin.SE3(R2, np.array([0, r, 0])), model="soft", mu=0.5, gamma=0.1)
    return Grasp([c1, c2])


def random_grasp(
    rng: np.random.Generator, k: int = 4, models=("frictionless", "point", "soft")
) -> Grasp:
    contacts = [
        Contact.from_point_normal(
            rng.normal(size=3), rng.normal(size=3), model=rng.choice(models), mu=0.5, gamma=0.02
        )
        for _ in range(k)
    ]
    return Grasp(contacts)


def test_seed_problem_5_grasp_map_entry_by_entry():
    G = box_grasp(1.0).grasp_map()
    assert G.shape == (6, 8)
    np.testing.assert_array_equal(G, SEED_G)


def test_library_box_grasp_is_problem_5():
    for r in (1.0, 0.05):
        expected = box_grasp(r).grasp_map()
        np.testing.assert_array_equal(statics.model.grasp.box_grasp(r).grasp_map(), expected)


def test_seed_problem_5_with_general_r():
    r = 2.5
    G = box_grasp(r).grasp_map()
    expected = SEED_G.copy()
    expected[3, 5], expected[5, 1], expected[5, 4], expected[3, 0] = r, r, -r, -r
    np.testing.assert_allclose(G, expected)


def test_grasp_map_in_another_object_frame_is_dual_adjoint_times_G(rng):
    for _ in range(20):
        grasp = random_grasp(rng, int(rng.integers(1, 6)))
        oMn = pin.exp6(rng.normal(size=6))
        moved = grasp.expressed_in(oMn)
        expected = oMn.inverse().toDualActionMatrix() @ grasp.grasp_map()
        np.testing.assert_allclose(moved.grasp_map(), expected, atol=1e-12)


def test_internal_force_basis_is_orthonormal_null_space(rng):
    for k in (1, 2, 3, 5):
        grasp = random_grasp(rng, k)
        N = grasp.internal_force_basis()
        G = grasp.grasp_map()
        assert N.shape == (grasp.dim, grasp.dim - np.linalg.matrix_rank(G))
        np.testing.assert_allclose(G @ N, 0.0, atol=1e-12)
        np.testing.assert_allclose(N.T @ N, np.eye(N.shape[1]), atol=1e-12)
        assert grasp.rank() == np.linalg.matrix_rank(G)


def test_seed_box_internal_forces_are_the_squeeze_and_twist():
    """Two opposing soft fingers: squeezing along the line and equal-opposite torsion."""
    grasp = box_grasp()
    N = grasp.internal_force_basis()
    assert N.shape == (8, 2)
    squeeze = np.array([0, 0, 1, 0, 0, 0, 1, 0]) / np.sqrt(2)
    twist = np.array([0, 0, 0, 1, 0, 0, 0, 1]) / np.sqrt(2)
    P = N @ N.T  # projector on the internal-force subspace
    np.testing.assert_allclose(P @ squeeze, squeeze, atol=1e-12)
    np.testing.assert_allclose(P @ twist, twist, atol=1e-12)


def test_stacked_span_faces_and_primitive_wrenches(rng):
    grasp = random_grasp(rng, 4)
    F = grasp.span_matrix(edges=6)
    H = grasp.face_matrix(edges=6)
    cones = grasp.cones(edges=6)
    assert F.shape == (grasp.dim, sum(c.span.shape[1] for c in cones))
    assert H.shape == (sum(c.faces.shape[0] for c in cones), grasp.dim)
    np.testing.assert_allclose(grasp.primitive_wrenches(edges=6), grasp.grasp_map() @ F)
    assert np.all(H @ F <= 1e-12)
    # Block structure: contact i's generators only touch contact i's components.
    col = 0
    for s, cone in zip(grasp.slices, cones):
        block = F[:, col : col + cone.span.shape[1]]
        np.testing.assert_array_equal(block[s], cone.span)
        assert np.count_nonzero(block) == np.count_nonzero(cone.span)
        col += cone.span.shape[1]
    assert grasp.span_matrix(edges=6) is F  # built once


def test_each_contact_gets_the_cone_of_its_own_friction():
    """Contacts of equal friction share one cone; a contact of other friction (or another
    model) gets its own, with its own coefficients in its block of ``H``."""
    soft, point = ContactModel.SOFT_FINGER, ContactModel.POINT
    frictions = [(soft, 0.5, 0.01), (soft, 0.5, 0.01), (soft, 0.2, 0.01), (point, 0.5, 0.0)]
    grasp = Grasp(
        [
            Contact.from_point_normal(p, -np.asarray(p, float), model, mu, gamma)
            for p, (model, mu, gamma) in zip(
                [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]], frictions
            )
        ]
    )
    cones = grasp.cones(edges=8)
    assert [(c.model, c.mu, c.gamma) for c in cones] == frictions
    assert cones[0] is cones[1] and cones[2] is not cones[0]
    H = grasp.face_matrix(edges=8)
    row = 0
    for s, (model, mu, gamma), cone in zip(grasp.slices, frictions, cones):
        block = H[row : row + cone.faces.shape[0], s]
        np.testing.assert_array_equal(block, polyhedral_cone(model, mu, gamma, 8).faces)
        row += cone.faces.shape[0]
    # A tangential force of 0.3 f_n fits mu = 0.5 but not mu = 0.2: the faces differ.
    f = np.array([0.3, 0.0, 1.0, 0.0])
    assert cones[0].margin(f) > 0.0 > cones[2].margin(f)


def test_split_and_slices(rng):
    grasp = random_grasp(rng, 3)
    f = np.arange(grasp.dim, dtype=float)
    parts = grasp.split(f)
    assert [len(p) for p in parts] == [c.dim for c in grasp.contacts]
    np.testing.assert_array_equal(np.concatenate(parts), f)


def test_from_points_normals():
    g = Grasp.from_points_normals([[0, -1, 0], [0, 1, 0]], [[0, 1, 0], [0, -1, 0]], "point", 0.4)
    assert len(g) == 2 and g.dim == 6
    assert g.contacts[0].mu == 0.4


def test_bad_grasp_input():
    with pytest.raises(statics.EmptyContactSetError):
        Grasp([])
    with pytest.raises(statics.InvalidValueError, match="Contact"):
        Grasp([pin.SE3.Identity()])
    assert isinstance(statics.EmptyContactSetError(), statics.StaticsError)
