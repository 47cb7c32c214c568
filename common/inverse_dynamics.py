"""The plan's joint torques: inverse dynamics with its contact wrenches (pinocchio numerics).

Problem (10) imposes the full dynamics at knot i (docs/trajectory.md):

    τ_i = rnea(q_i, v_i, a_i) − Σ_k J_k(q_i)ᵀ w_{k,i},   a_i = (v_{i+1} − v_i)/dt_i,

over the robot's active interfaces k (hands, feet; a box interface's wrench acts on the
box). J_k is the 6×nv ``LOCAL_WORLD_ALIGNED`` Jacobian of the link point p_{k,i} (the
stored contact point), so a world wrench (force, moment about p) maps through Jᵀ. The six
floating-base rows of τ_i vanish for a valid plan; its joint rows are the joint torques
[N·m]. The hold of c_K at the last knot is the static case: rnea(q_N, 0, 0) −
Σ_k J_k(q_N)ᵀ w_hold,k. The tracking controller's feedforward
(``workers.simulate.controller``) and the dense export (``common.dense``) both read them
here.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from locoman.common.robot import RobotModel
from locoman.common.trajectory import Trajectory


def plan_torques(traj: Trajectory, robot: RobotModel) -> tuple[np.ndarray, np.ndarray]:
    """(τ_i per interval (N, nv), τ of the hold at the last knot (nv,)) [N, N·m].

    τ_i = rnea(q_i, v_i, a_i) − Σ_k J_k(q_i)ᵀ w_{k,i} with a_i = (v_{i+1} − v_i)/dt_i; the
    hold: rnea(q_N, 0, 0) − Σ_k J_k(q_N)ᵀ w_hold,k (zero wrenches when not recorded).
    """
    model = robot.model
    data = model.createData()
    sc = traj.scenario_obj()
    frames = {
        n: model.getFrameId(sc.interface(n).frame)
        for n in traj.interfaces
        if sc.interface(n).body == "robot"
    }
    cols = {n: traj.interfaces.index(n) for n in frames}

    def torque(q, v, a, wrenches, points):
        tau = np.array(pin.rnea(model, data, q, v, a))
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        for name, fid in frames.items():
            w = wrenches[cols[name]]
            if not np.any(w):
                continue
            joint = model.frames[fid].parentJoint
            J = np.array(pin.getJointJacobian(model, data, joint, pin.LOCAL_WORLD_ALIGNED))
            r = np.asarray(points[cols[name]]) - data.oMi[joint].translation
            J[0:3] -= np.cross(r, J[3:6].T).T  # the Jacobian of the contact point
            tau -= J.T @ w
        return tau

    taus = np.zeros((traj.n_intervals, model.nv))
    for i, dt in enumerate(traj.dt):
        a = (traj.v[i + 1] - traj.v[i]) / dt
        taus[i] = torque(traj.q[i], traj.v[i], a, traj.wrenches[i], traj.contact_points[i])
    zero = np.zeros(model.nv)
    if len(traj.hold_wrenches):
        hold = torque(traj.q[-1], zero, zero, traj.hold_wrenches, traj.hold_points)
    else:
        hold = torque(
            traj.q[-1], zero, zero, np.zeros_like(traj.wrenches[-1]), traj.contact_points[-1]
        )
    return taus, hold
