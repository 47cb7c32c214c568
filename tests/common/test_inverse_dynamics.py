"""The plan's torques (common/inverse_dynamics.py) against the validator's, on a real solve."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from locoman.common.dense import densify
from locoman.common.inverse_dynamics import plan_torques
from locoman.common.modes import Mode
from locoman.common.robot import load_robot
from locoman.workers.validate.dynamics import joint_torques
from locoman.workers.validate.kinematics import Scene


@pytest.fixture(scope="module")
def scene(lift_solution):
    """The validator's Scene of the validated lift."""
    sc, result = lift_solution
    assert result.validated, result.failures
    traj = result.trajectory
    modes = tuple(Mode.parse(text, sc) for text in traj.modes)
    return Scene(traj, sc, load_robot(sc.robot.locked_joints), modes)


def _hold_torque(s: Scene) -> np.ndarray:
    """The validator's hold torque at knot N (workers/validate/hold.py's computation)."""
    traj, model = s.traj, s.robot.model
    data = model.createData()
    q = traj.q[-1]
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    tau = np.array(pin.rnea(model, data, q, traj.v[-1], np.zeros(model.nv)))
    for name in s.robot_interfaces:
        fid = model.getFrameId(s.scenario.interface(name).frame)
        point = traj.hold_points[s.col(name)]
        tau -= s.point_jacobian(data, fid, point).T @ traj.hold_wrenches[s.col(name)]
    return tau


def test_plan_torques_are_the_validators_inverse_dynamics(scene):
    """τ_i of every interval and the hold's τ equal the validator's RNEA − Σ Jᵀw (1e-9 N·m),
    and their floating-base rows are balanced (below 1e-3·Mg)."""
    taus, hold = plan_torques(scene.traj, scene.robot)
    weight = scene.robot.mass * 9.81
    for i in range(scene.traj.n_intervals):
        expected = joint_torques(scene, i)
        assert np.allclose(taus[i], expected, rtol=0, atol=1e-9), i
        assert np.max(np.abs(taus[i, :6])) < 1e-3 * weight, i
    assert np.allclose(hold, _hold_torque(scene), rtol=0, atol=1e-9)
    assert np.max(np.abs(hold[:6])) < 1e-3 * weight


def test_dense_torques_at_the_knots_are_the_validators(scene):
    """The dense file's τ at t[i] is the validator's joint rows at knot i, and at t_N
    the hold's."""
    d = densify(scene.traj, scene.robot)
    for i in range(scene.traj.n_intervals):
        assert np.allclose(d.tau[i], joint_torques(scene, i)[6:], rtol=0, atol=1e-9), i
    assert np.allclose(d.tau[-1], _hold_torque(scene)[6:], rtol=0, atol=1e-9)
    assert d.tau.shape[1] == len(scene.robot.joint_names)
