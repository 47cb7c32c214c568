"""Collision primitives: CasADi signed distances agree with coal, incl. penetration."""

import casadi as ca
import numpy as np
import pytest

from locoman.common.errors import ModelError
from locoman.common.robot import (
    PAIR_KINDS,
    SPHERES,
    CollisionModel,
    SymbolicModel,
    coal_distances,
    collision_pairs,
    load_robot,
)
from locoman.common.robot.collision import SMOOTH_EPS, coal_box_distance

from .test_robot_symbolic import random_q


@pytest.fixture(scope="module")
def setup():
    robot = load_robot()
    cm = CollisionModel(SymbolicModel(robot.model))
    pairs = collision_pairs()
    return robot, cm, pairs, cm.distance_function(pairs)


def random_scene(rng):
    """Object and table placed near the robot so that many pairs penetrate."""
    quat = rng.normal(size=4)
    pose = np.concatenate(
        [rng.uniform([0.0, -0.3, 0.0], [0.6, 0.3, 1.0]), quat / np.linalg.norm(quat)]
    )
    oh = rng.uniform(0.05, 0.25, 3)
    tc = rng.uniform([0.2, -0.4, 0.1], [0.9, 0.4, 0.5])
    th = rng.uniform(0.1, 0.5, 3)
    return pose, oh, tc, th


def test_distances_match_coal(setup):
    """All pair distances equal coal's to ≤ 1e-6, penetrations with the same sign."""
    robot, _, pairs, f = setup
    rng = np.random.default_rng(7)
    n_neg = 0
    for _ in range(50):
        q = random_q(robot.model, rng)
        q[0:3] = [0.0, 0.0, rng.uniform(0.3, 0.9)]
        args = (q, *random_scene(rng))
        d = np.array(f(*args)).ravel()
        ref = coal_distances(robot.model, *args, pairs)
        assert np.max(np.abs(d - ref)) <= 1e-6
        assert np.all(np.sign(d[np.abs(ref) > 1e-6]) == np.sign(ref[np.abs(ref) > 1e-6]))
        n_neg += int(np.sum(ref < 0))
    assert n_neg > 100  # the test really exercises penetration


def test_standing_posture_collision_free(setup):
    """At q_standing no self pair penetrates and the feet sit 2 mm above the floor."""
    robot, _, _, _ = setup
    pairs = collision_pairs(["arm_body", "arm_arm", "robot_floor"])
    far = ([0, 0, -5, 0, 0, 0, 1], [0.1] * 3, [5, 0, 0], [0.1] * 3)
    d = coal_distances(robot.model, robot.q_standing, *far, pairs)
    assert np.min(d) == pytest.approx(0.002, abs=1e-9)


def test_gradients_and_hessians_finite(setup):
    """Jacobian and Hessian of the distances are finite, also at touching contact."""
    robot, cm, pairs, _ = setup
    q, pose = cm.symbolic.q, ca.SX.sym("pose", 7)
    oh, tc, th = ca.SX.sym("oh", 3), ca.SX.sym("tc", 3), ca.SX.sym("th", 3)
    d = cm.distance_function(pairs)(q, pose, oh, tc, th)
    x = ca.vertcat(q, pose)
    H = ca.Function("H", [x, oh, tc, th], [ca.hessian(ca.sum1(d), x)[0], ca.jacobian(d, x)])
    # object box centred exactly on a hand sphere centre, table face touching the object
    qs = robot.q_standing
    c = np.array(ca.Function("c", [q], [cm.sphere_center("left_hand_0")])(qs)).ravel()
    for pose_v in (np.r_[c, 0, 0, 0, 1], np.r_[0.5, 0.0, 0.3, 0, 0, 0, 1]):
        h, j = H(np.r_[qs, pose_v], [0.1] * 3, [0.5, 0, 0.1], [0.2, 0.2, 0.1])
        assert np.all(np.isfinite(np.array(h))) and np.all(np.isfinite(np.array(j)))


def test_object_samples_bound_exact_box_distance():
    """Object-vs-table sample distances are ≥ the exact coal box-box distance."""
    robot = load_robot()
    cm = CollisionModel(SymbolicModel(robot.model))
    pairs = collision_pairs(["object_table"])
    f = cm.distance_function(pairs)
    rng = np.random.default_rng(11)
    for _ in range(20):
        pose, oh, tc, th = random_scene(rng)
        pose[2] += 1.2  # above the table top
        dmin = float(np.min(np.array(f(robot.q_standing, pose, oh, tc, th))))
        exact = coal_box_distance(pose, oh, np.r_[tc, 0, 0, 0, 1], th)
        assert dmin >= exact - 2 * SMOOTH_EPS


def test_pair_bookkeeping():
    """Pair kinds are validated and every sphere is on an existing frame."""
    robot = load_robot()
    assert 20 <= len(SPHERES) <= 42
    assert all(robot.model.existFrame(s.frame) for s in SPHERES)
    assert {p.kind for p in collision_pairs()} == set(PAIR_KINDS)
    with pytest.raises(ModelError, match="valid"):
        collision_pairs(["robot_ceiling"])
