"""Physical figures of a trajectory for the benchmarks (issue: physically honest TO).

``physical_figures(traj)`` → palm moments against their contact wrench cones, the
largest integrated momentum drift of the robot and the box, and the final speeds.
Independent of the solver: pinocchio numerics through ``workers.validate`` (the
drifts are its ``integrated_*`` residuals).
Units: [N], [N·m], [m/s], [rad/s].
"""

from __future__ import annotations

import numpy as np

from locoman.common.contact_rules import torsion_limit
from locoman.common.robot import load_robot
from locoman.common.trajectory import Trajectory
from locoman.workers.validate import validate
from locoman.workers.validate.kinematics import Scene


def physical_figures(traj: Trajectory) -> dict:
    """Worst palm moment vs its cone, integrated drifts, final box and robot speeds."""
    from locoman.common.modes import Mode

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
    res = validate(traj, sc, robot=robot).residuals  # the drifts are validator checks
    tw = traj.object_twist[-1]
    return {
        "palm_max_moment_Nm": palm_moment,
        "palm_normal_force_at_max_N": palm_fn,
        "palm_moment_over_cone_Nm": palm_excess if np.isfinite(palm_excess) else None,
        "robot_drift_N": res["integrated_momentum"],
        "robot_drift_Nm": res["integrated_angular_momentum"],
        "box_drift_N": res["object_integrated_momentum"],
        "box_drift_Nm": res["object_integrated_angular_momentum"],
        "final_box_speed_mps": float(np.linalg.norm(tw[:3])),
        "final_box_spin_radps": float(np.linalg.norm(tw[3:])),
        "final_robot_speed": float(np.max(np.abs(traj.v[-1]))),
        "duration_s": float(traj.t[-1]),
    }
