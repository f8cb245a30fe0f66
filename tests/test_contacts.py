"""Contact models, frames, bases and input validation."""

import numpy as np
import pinocchio as pin
import pytest

import statics
from statics import Contact, ContactModel


@pytest.mark.parametrize(
    ("alias", "model", "columns"),
    [
        ("frictionless", ContactModel.FRICTIONLESS, [2]),
        ("point", ContactModel.POINT, [0, 1, 2]),
        ("soft", ContactModel.SOFT_FINGER, [0, 1, 2, 5]),
        ("SOFT_FINGER", ContactModel.SOFT_FINGER, [0, 1, 2, 5]),
    ],
)
def test_model_aliases_and_bases(alias, model, columns):
    assert ContactModel.parse(alias) is model
    assert model.dim == len(columns)
    np.testing.assert_array_equal(model.basis, np.eye(6)[:, columns])
    assert model.basis[2, model.normal_index] == 1.0


def test_seed_soft_finger_basis():
    B = np.zeros((6, 4))
    B[0, 0] = B[1, 1] = B[2, 2] = B[5, 3] = 1.0
    np.testing.assert_array_equal(ContactModel.SOFT_FINGER.basis, B)


def test_unknown_model_lists_aliases():
    with pytest.raises(statics.UnknownNameError, match="'soft'") as err:
        ContactModel.parse("sotf")
    assert "soft" in err.value.close_matches
    assert "frictionless" in err.value.available


def test_grasp_block_is_dual_adjoint_times_basis(rng):
    for model in ContactModel:
        M = pin.exp6(rng.normal(size=6))
        c = Contact(M, model=model, mu=0.4, gamma=0.01)
        np.testing.assert_allclose(c.grasp_block, M.toDualActionMatrix() @ model.basis)
        # G_i f is the wrench B f moved from c to o.
        f = rng.normal(size=model.dim)
        np.testing.assert_allclose(
            c.grasp_block @ f, M.act(pin.Force(model.basis @ f)).vector, atol=1e-13
        )


def test_from_point_normal_builds_orthonormal_deterministic_frame(rng):
    for n in [*rng.normal(size=(50, 3)), [0, 0, 1.0], [0, 0, -2.0], [1.0, 1.0, 0.0]]:
        p = rng.normal(size=3)
        c = Contact.from_point_normal(p, n, model="soft", mu=0.3, gamma=0.02)
        R = c.oMc.rotation
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-14)
        assert np.linalg.det(R) == pytest.approx(1.0)
        np.testing.assert_allclose(c.normal, np.asarray(n) / np.linalg.norm(n), atol=1e-15)
        np.testing.assert_allclose(c.point, p)
        again = Contact.from_point_normal(p, n, model="soft", mu=0.3, gamma=0.02)
        np.testing.assert_array_equal(again.oMc.rotation, R)
    # x is the world axis least aligned with the normal, made orthogonal to it.
    c = Contact.from_point_normal([0, 0, 0], [0, 0, 1])
    np.testing.assert_allclose(c.oMc.rotation, np.eye(3))


def test_contact_is_immutable_and_copies_its_pose(rng):
    M = pin.exp6(rng.normal(size=6))
    c = Contact(M)
    M.translation = np.zeros(3)
    assert not np.allclose(c.oMc.translation, 0.0)
    with pytest.raises(AttributeError):
        c.mu = 2.0
    with pytest.raises(ValueError):
        c.grasp_block[0, 0] = 1.0


def test_bad_contact_input():
    with pytest.raises(statics.InvalidValueError, match="mu"):
        Contact(pin.SE3.Identity(), mu=-0.1)
    with pytest.raises(statics.InvalidValueError, match="gamma"):
        Contact(pin.SE3.Identity(), model="soft", mu=0.5, gamma=-0.01)
    with pytest.raises(statics.InvalidValueError, match="'frictionless'"):
        Contact(pin.SE3.Identity(), model="point", mu=0.0)
    with pytest.raises(statics.InvalidValueError, match="'point'"):
        Contact(pin.SE3.Identity(), model="soft", mu=0.5, gamma=0.0)
    with pytest.raises(statics.InvalidValueError, match="normal"):
        Contact.from_point_normal([0, 0, 0], [0, 0, 0])
    with pytest.raises(statics.NonFiniteError):
        Contact.from_point_normal([np.nan, 0, 0], [0, 0, 1])
    with pytest.raises(statics.NonFiniteError):
        Contact.from_point_normal([0, 0, 0], [0, np.inf, 1])
    with pytest.raises(statics.InvalidValueError, match="mu"):
        Contact(pin.SE3.Identity(), mu=float("nan"))
    with pytest.raises(statics.ShapeError):
        Contact.from_point_normal([0, 0], [0, 0, 1])
    bad = pin.SE3.Identity()
    bad.rotation = np.diag([1.0, 1.0, 1.01])
    with pytest.raises(statics.InvalidRotationError):
        Contact(bad)
    # A frictionless contact keeps no friction: mu = 0 is fine there.
    Contact(pin.SE3.Identity(), model="frictionless", mu=0.0)
