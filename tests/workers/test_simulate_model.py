"""The MuJoCo scene model is the project's own robot and scene: the same masses and CoM as
pinocchio, the same state through the conversions, contact forces that carry the weight."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from locoman.common.robot import load_robot
from locoman.common.scenario_files import load_scenario
from locoman.workers.kinematic.problem import initial_configuration
from locoman.workers.simulate.model import build_model
from locoman.workers.simulate.record import contact_wrenches
from locoman.workers.simulate.state import StateMap, free_from_mujoco, free_to_mujoco


@pytest.fixture(scope="module")
def scene():
    sc = load_scenario("scenario1")
    return sc, build_model(sc)


def _standing(sc, sm):
    """MjData at the scenario's initial robot and box state."""
    m = sm.model
    d = mujoco.MjData(m)
    smap = StateMap(m, sm.joint_qpos(), sm.joint_dof())
    q0, box0 = initial_configuration(sc)
    smap.write(d, q0, np.zeros(sm.robot.model.nv), box0, np.zeros(6))
    mujoco.mj_forward(m, d)
    return m, d, smap, q0, box0


def test_total_mass_matches_pinocchio(scene):
    """The robot's bodies weigh what pinocchio's model weighs, within 1 g."""
    sc, sm = scene
    m = sm.model
    box = sm.body("box")
    robot_mass = sum(m.body_mass[b] for b in range(1, m.nbody) if b != box)
    assert abs(robot_mass - load_robot().mass) <= 1e-3
    assert abs(m.body_mass[box] - sc.box.mass) <= 1e-9


def test_standing_com_matches_pinocchio(scene):
    """At the initial configuration the robot's CoM in MuJoCo is pinocchio's within 1 mm."""
    sc, sm = scene
    m, d, _, q0, _ = _standing(sc, sm)
    robot = sm.robot
    data = robot.model.createData()
    com = pin.centerOfMass(robot.model, data, q0)
    pelvis = sm.body("pelvis")
    assert np.linalg.norm(d.subtree_com[pelvis] - com) <= 1e-3


@pytest.mark.parametrize("seed", range(5))
def test_free_joint_conversion_round_trips(seed):
    """A pinocchio pose and body twist survive the MuJoCo free-joint conversion."""
    rng = np.random.default_rng(seed)
    quat = rng.normal(size=4)
    quat /= np.linalg.norm(quat)
    pose, twist = np.r_[rng.normal(size=3), quat], rng.normal(size=6)
    back_pose, back_twist = free_from_mujoco(*free_to_mujoco(pose, twist))
    same = np.allclose(back_pose, pose) or np.allclose(back_pose[3:], -pose[3:])
    assert same and np.allclose(back_pose[:3], pose[:3])
    assert np.allclose(back_twist, twist)


def test_robot_state_round_trips(scene):
    """Writing a robot and box state into MjData and reading it back returns it."""
    sc, sm = scene
    m, d, smap, q0, box0 = _standing(sc, sm)
    rng = np.random.default_rng(0)
    v = rng.normal(size=sm.robot.model.nv)
    box_twist = rng.normal(size=6)
    smap.write(d, q0, v, box0, box_twist)
    q, vv, pose, tw = smap.read(d.qpos, d.qvel)
    assert np.allclose(q, q0) and np.allclose(vv, v)
    assert np.allclose(pose[:3], box0[:3]) and np.allclose(tw, box_twist)


def test_soles_carry_the_standing_robot(scene):
    """Standing at rest, the soles' contact forces push up and sum to the robot's weight,
    and the floor pushes the box up with its weight."""
    sc, sm = scene
    m, d, _, _, _ = _standing(sc, sm)
    d.ctrl[sm.actuators()] = d.qpos[sm.joint_qpos()]  # PD on the standing posture
    for _ in range(2500):  # 2.5 s: PD alone sags into the contacts, then rests
        mujoco.mj_step(m, d)
    assert np.abs(d.qvel).max() < 1e-3  # at rest
    names = ("left_foot", "right_foot", "box_bottom")
    w = contact_wrenches(sm, d, names)
    weight = load_robot().mass * 9.81
    assert w[0, 2] > 0 and w[1, 2] > 0
    assert abs(w[0, 2] + w[1, 2] - weight) <= 0.02 * weight
    assert abs(w[2, 2] - sc.box.mass * 9.81) <= 0.02 * sc.box.mass * 9.81
