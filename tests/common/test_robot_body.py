"""Rigid box object: inertia, pose integration and Newton–Euler residual."""

import numpy as np
import pinocchio as pin
import pytest

from locoman.common.errors import ModelError
from locoman.common.robot import RigidBox


def test_default_inertia_is_homogeneous_box():
    """Default inertia equals pinocchio's Inertia.FromBox."""
    box = RigidBox((0.3, 0.4, 0.2), 2.0)
    assert np.allclose(box.inertia, pin.Inertia.FromBox(2.0, 0.3, 0.4, 0.2).inertia)


def test_bad_box_raises():
    """Non-positive sizes or mass and non-SPD inertia are ModelErrors."""
    for kwargs in (
        {"size": (0.3, -1, 0.2), "mass": 1},
        {"size": (1, 1, 1), "mass": 0},
        {"size": (1, 1, 1), "mass": 1, "inertia": -np.eye(3)},
    ):
        with pytest.raises(ModelError):
            RigidBox(**kwargs)


def test_integrate_matches_pinocchio_exp6():
    """pose ⊕ ν dt equals M · pin.exp6(ν dt), and difference inverts it."""
    box = RigidBox((0.3, 0.3, 0.3), 1.0)
    integ, diff = box.integrate(), box.difference()
    rng = np.random.default_rng(5)
    for _ in range(50):
        quat = rng.normal(size=4)
        quat /= np.linalg.norm(quat)
        pose = np.r_[rng.normal(size=3), quat]
        nu, dt = rng.normal(size=6), 0.1
        M = pin.XYZQUATToSE3(pose) * pin.exp6(nu * dt)
        got = np.array(integ(pose, nu, dt)).ravel()
        assert np.allclose(pin.XYZQUATToSE3(got).homogeneous, M.homogeneous, atol=1e-12)
        assert np.allclose(np.array(diff(pose, got)).ravel(), nu * dt, atol=1e-12)


def test_newton_euler_residual():
    """Residual vanishes for free fall, for a static support, and matches m a + ω×Iω."""
    box = RigidBox((0.3, 0.4, 0.2), 2.0)
    ne0, ne1 = box.newton_euler(0), box.newton_euler(1)
    rng = np.random.default_rng(9)
    quat = rng.normal(size=4)
    quat /= np.linalg.norm(quat)
    pose = np.r_[0.1, 0.2, 0.3, quat]
    R = pin.Quaternion(quat[3], *quat[:3]).toRotationMatrix()
    # free fall, not rotating: body-frame acceleration = Rᵀ g
    r = np.array(
        ne0(
            pose,
            np.zeros(6),
            np.r_[R.T @ [0, 0, -9.81], 0, 0, 0],
            np.zeros((6, 0)),
            np.zeros((3, 0)),
        )
    ).ravel()
    assert np.allclose(r, 0, atol=1e-12)
    # static: support force m g at a point below the centre
    W = np.array([[0, 0, 2 * 9.81, 0, 0, 0]]).T
    r = np.array(ne1(pose, np.zeros(6), np.zeros(6), W, np.array([[0.1, 0.2, 0.2]]).T)).ravel()
    assert np.allclose(r, 0, atol=1e-12)
    # off-centre force produces the lever moment
    r = np.array(
        ne1(
            pose,
            np.zeros(6),
            np.zeros(6),
            np.array([[1.0, 0, 2 * 9.81, 0, 0, 0]]).T,
            np.array([[0.1, 0.2, 0.4]]).T,
        )
    ).ravel()
    assert np.allclose(r[3:], -R.T @ np.cross([0, 0, 0.1], [1.0, 0, 2 * 9.81]), atol=1e-12)
    # gyroscopic term with spin and no wrench except gravity compensation
    w = np.array([0.0, 1.0, 2.0])
    r = np.array(
        ne1(pose, np.r_[0, 0, 0, w], np.zeros(6), W, np.array([[0.1, 0.2, 0.3]]).T)
    ).ravel()
    assert np.allclose(r[3:], np.cross(w, box.inertia @ w), atol=1e-12)
