"""The plan's joint torques: inverse dynamics with its contact wrenches (pinocchio numerics).

Problem (10) imposes the full dynamics at knot i (docs/trajectory.md):

    τ_i = rnea(q_i, v_i, ã_i) − Σ_k J_k(q_i)ᵀ w_{k,i},   ã_i = (ã_b, a_i,joints),

over the robot's active interfaces k (hands, feet; a box interface's wrench acts on the
box), with a_i = (v_{i+1} − v_i)/dt_i the integration's acceleration. J_k is the 6×nv
``LOCAL_WORLD_ALIGNED`` Jacobian of the link point p_{k,i} (the stored contact point), so
a world wrench (force, moment about p) maps through Jᵀ. The base acceleration ã_b is the
one that balances the six floating-base rows (:func:`balance_base`): the robot's
momentum integrates exactly by the wrenches between knots, so the integration's own base
acceleration differs from ã_b by the scheme's truncation. The joint rows of τ_i are the
joint torques [N·m]. The hold of c_K at the last knot is the static case: rnea(q_N, 0, 0) −
Σ_k J_k(q_N)ᵀ w_hold,k. The tracking controller's feedforward
(``workers.simulate.controller``) and the dense export (``common.dense``) both read them
here.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from locoman.common.robot import RobotModel
from locoman.common.trajectory import Trajectory


def mass_matrix(model, data, q: np.ndarray) -> np.ndarray:
    """The full joint-space mass matrix M(q) (pinocchio's crba fills the upper triangle)."""
    M = np.array(pin.crba(model, data, q))
    return np.triu(M) + np.triu(M, 1).T


def balance_base(M: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(τ with zero floating-base rows, the base acceleration change δ [m/s², rad/s²]).

    rnea(q, v, a + (δ, 0)) = rnea(q, v, a) + M[:, :6] δ, so δ = −M_bb⁻¹ τ_b puts the base
    rows of ``tau`` (an rnea − Σ Jᵀw at (q, v, a)) to zero; ``M`` is the mass matrix at q.
    """
    delta = -np.linalg.solve(M[:6, :6], tau[:6])
    out = tau + M[:, :6] @ delta
    out[:6] = 0.0
    return out, delta


def plan_torques(traj: Trajectory, robot: RobotModel) -> tuple[np.ndarray, np.ndarray]:
    """(τ_i per interval (N, nv), τ of the hold at the last knot (nv,)) [N, N·m].

    τ_i = rnea(q_i, v_i, ã_i) − Σ_k J_k(q_i)ᵀ w_{k,i}, its base rows balanced by ã_b
    (:func:`balance_base`); the hold: rnea(q_N, 0, 0) − Σ_k J_k(q_N)ᵀ w_hold,k, static
    (zero wrenches when not recorded).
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
        tau = torque(traj.q[i], traj.v[i], a, traj.wrenches[i], traj.contact_points[i])
        taus[i] = balance_base(mass_matrix(model, data, traj.q[i]), tau)[0]
    zero = np.zeros(model.nv)
    if len(traj.hold_wrenches):
        hold = torque(traj.q[-1], zero, zero, traj.hold_wrenches, traj.hold_points)
    else:
        hold = torque(
            traj.q[-1], zero, zero, np.zeros_like(traj.wrenches[-1]), traj.contact_points[-1]
        )
    return taus, hold
