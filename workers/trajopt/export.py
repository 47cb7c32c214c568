"""A solution of problem (10) as a trajectory file (docs/trajectory.md) and its J_jerk.

``export(problem, x)`` maps the decision vector to the file's layout: q = q_ref ⊕ dq per
knot, the box pose from its reference and offset, h recomputed by pinocchio, wrenches
unscaled [N, N·m] with their contact points (and those of the hold of c_K at the last
knot), the stage of every interval and the durations [s]. ``jerk(traj)`` is J_jerk of
eq. (15): Σ‖jerk_i‖² [rad²/s⁶] from finite differences of a_i = (v_{i+1} − v_i)/dt_i.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from locoman.common.trajectory import Trajectory
from locoman.workers.trajopt.constants import WRENCH_SCALE
from locoman.workers.trajopt.warmstart import contact_point

if TYPE_CHECKING:
    from locoman.workers.trajopt.solve import TrajoptProblem


def jerk(traj: Trajectory) -> float:
    """J_jerk = Σ ‖jerk_i‖², jerk from finite differences of the accelerations."""
    dt = traj.dt
    a = np.diff(traj.v, axis=0) / dt[:, None]
    j = np.diff(a, axis=0) / dt[1:, None]
    return float(np.sum(j * j))


def export(problem: TrajoptProblem, x: np.ndarray) -> Trajectory:
    """The solution in the trajectory-file layout (docs/trajectory.md)."""
    tr, sc, ws = problem.transcription, problem.scenario, problem.warm
    pcs, N = tr.pieces, tr.N
    model = pcs.robot.model
    data = model.createData()
    X, U, T = tr.unpack(x)
    q = np.array([pin.integrate(model, ws.qref[j], X[j, pcs.xs("dq")]) for j in range(N + 1)])
    v = X[:, pcs.xs("v")].copy()
    pose = np.zeros((N + 1, 7))
    for j in range(N + 1):
        d = X[j, pcs.xs("dobj")]
        R = pin.Quaternion(*ws.oref[j, [6, 3, 4, 5]]).toRotationMatrix() @ pin.exp3(d[3:])
        quat = pin.Quaternion(R).coeffs()
        pose[j] = np.concatenate([ws.oref[j, :3] + d[:3], quat])
    h = np.array(
        [pin.computeCentroidalMomentum(model, data, q[j], v[j]).vector for j in range(N + 1)]
    )
    na = len(sc.active)
    W = np.stack([U[:, pcs.us("w", k)] * WRENCH_SCALE for k in range(na)], axis=1)
    P = np.zeros((N, na, 3))
    for i in range(N):
        pin.framesForwardKinematics(model, data, q[i])
        for k, name in enumerate(sc.active):
            P[i, k] = contact_point(sc, pcs.robot, data, name, q[i], pose[i])
    hold = tr.hold(x)
    W_hold = np.stack([hold[pcs.us("w", k)] * WRENCH_SCALE for k in range(na)])
    pin.framesForwardKinematics(model, data, q[N])
    P_hold = np.array(
        [contact_point(sc, pcs.robot, data, name, q[N], pose[N]) for name in sc.active]
    )
    dt = np.repeat(T / tr.knots, tr.knots)
    t = np.concatenate([[0.0], np.cumsum(dt)])
    return Trajectory(
        t=t,
        q=q,
        v=v,
        h=h,
        object_pose=pose,
        object_twist=X[:, pcs.xs("twist")].copy(),
        wrenches=W,
        contact_points=P,
        interfaces=tuple(sc.active),
        mode_index=np.arange(N) // tr.knots,
        modes=tuple(m.format() for m in problem.prefix.modes),
        durations=T,
        scenario=sc.text,
        joint_names=pcs.robot.joint_names,
        hold_wrenches=W_hold,
        hold_points=P_hold,
    )
