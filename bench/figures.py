"""Physical figures of a trajectory for the benchmarks (issue: physically honest TO).

``physical_figures(traj)`` → palm moments against their contact wrench cones, the
largest integrated momentum drift of the robot and the box, and the final speeds.
Independent of the solver: pinocchio numerics through ``workers.validate``'s scene.
Units: [N], [N·m], [m/s], [rad/s].
"""

from __future__ import annotations

import numpy as np

from common.contact_rules import torsion_limit
from common.robot import load_robot
from common.trajectory import Trajectory
from workers.validate.kinematics import Scene, pose_matrix


def physical_figures(traj: Trajectory) -> dict:
    """Worst palm moment vs its cone, integrated drifts, final box and robot speeds."""
    from common.modes import Mode

    sc = traj.scenario_obj()
    robot = load_robot(sc.robot.locked_joints)
    modes = tuple(Mode.parse(m, sc) for m in traj.modes)
    s = Scene(traj, sc, robot, modes)
    palm_moment, palm_excess, palm_fn = 0.0, -np.inf, 0.0
    for i in range(traj.n_intervals):
        mode = modes[int(traj.mode_index[i])]
        for st in mode.states:
            if st.free or sc.interface(st.partner).body != "object":
                continue
            w = s.wrench(i, st.interface)
            _, Ra = s.interface_frame(st.interface, i)
            zp = s.interface_frame(st.partner, i)[1][:, 2]
            fn = float(zp @ w[:3])
            m = Ra.T @ w[3:]
            hx, hy = sc.interface(st.interface).patch
            mu = sc.interface(st.partner).friction
            lim = np.array([hy * fn, hx * fn, torsion_limit((hx, hy), mu, max(fn, 0.0))])
            ex = float(np.max(np.abs(m) - lim))
            if float(np.max(np.abs(m))) > palm_moment:
                palm_moment, palm_fn = float(np.max(np.abs(m))), fn
            palm_excess = max(palm_excess, ex)
    weight = robot.mass * s.gravity
    lin, ang, blin, bang = 0.0, 0.0, 0.0, 0.0
    from workers.validate.dynamics import object_wrenches

    m_box, inertia = sc.box.mass, np.diag(sc.box.inertia)
    for i, dt in enumerate(traj.dt):
        force, moment = weight.copy(), np.zeros(3)
        for name in s.robot_interfaces:
            w, p = s.wrench(i, name), s.point(i, name)
            force += w[:3]
            moment += np.cross(p - s.com[i], w[:3]) + w[3:]
        d = (traj.h[i + 1] - traj.h[i]) / dt - np.concatenate([force, moment])
        lin, ang = max(lin, float(np.max(np.abs(d[:3])))), max(ang, float(np.max(np.abs(d[3:]))))
        pose, nu = traj.object_pose[i], traj.object_twist[i]
        R, R1, nu1 = (
            pose_matrix(pose),
            pose_matrix(traj.object_pose[i + 1]),
            traj.object_twist[i + 1],
        )
        f, t = m_box * s.gravity, np.zeros(3)
        for w, p in object_wrenches(s, i):
            f, t = f + w[:3], t + w[3:] + np.cross(p - pose[:3], w[:3])
        blin = max(blin, float(np.max(np.abs(m_box * (R1 @ nu1[:3] - R @ nu[:3]) / dt - f))))
        bang = max(
            bang, float(np.max(np.abs((R1 @ inertia @ nu1[3:] - R @ inertia @ nu[3:]) / dt - t)))
        )
    tw = traj.object_twist[-1]
    return {
        "palm_max_moment_Nm": palm_moment,
        "palm_normal_force_at_max_N": palm_fn,
        "palm_moment_over_cone_Nm": palm_excess if np.isfinite(palm_excess) else None,
        "robot_drift_N": lin,
        "robot_drift_Nm": ang,
        "box_drift_N": blin,
        "box_drift_Nm": bang,
        "final_box_speed_mps": float(np.linalg.norm(tw[:3])),
        "final_box_spin_radps": float(np.linalg.norm(tw[3:])),
        "final_robot_speed": float(np.max(np.abs(traj.v[-1]))),
        "duration_s": float(traj.t[-1]),
    }
