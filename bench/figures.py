"""Physical figures of a trajectory for the benchmarks.

``physical_figures(traj)`` → palm moments against their contact wrench cones, the
largest integrated momentum drift of the robot and the box, the largest and median
drift per interval as a fraction of the validator's bound, the knot-wise readings
(``momentum_rate``, ``object_newton_euler``), and the final speeds.
Independent of the solver: pinocchio numerics through ``workers.validate`` (the
drifts are its ``integrated_*`` residuals).
Units: [N], [N·m], [m/s], [rad/s].
"""

from __future__ import annotations

import numpy as np

from locoman.common.contact_rules import torsion_limit
from locoman.common.robot import load_robot
from locoman.common.trajectory import Trajectory
from locoman.workers.validate import dynamics, validate
from locoman.workers.validate.kinematics import Scene
from locoman.workers.validate.report import Recorder, tolerances

#: per-interval drift checks → their figure prefix
DRIFTS = {
    "integrated_momentum": "robot_N",
    "integrated_angular_momentum": "robot_Nm",
    "object_integrated_momentum": "box_N",
    "object_integrated_angular_momentum": "box_Nm",
}


class _Every(Recorder):
    """A Recorder that keeps every residual of a check, not only the worst."""

    def __init__(self, tol):
        super().__init__(tol)
        self.values: dict[str, list[float]] = {}

    def add(self, check, value, where=""):
        self.values.setdefault(check, []).append(float(value))
        super().add(check, value, where)


def drift_profile(s: Scene) -> dict:
    """Per drift check: largest and median |e_i| over the intervals as a fraction of the
    validator's bound (1 = at the tolerance)."""
    tol = tolerances(s.robot.mass * 9.81, s.scenario.box.mass * 9.81)
    rec = _Every(tol)
    dynamics.check_momentum(s, rec)
    dynamics.check_object(s, rec)
    out = {}
    for check, name in DRIFTS.items():
        v = np.asarray(rec.values[check]) / tol[check]
        out[f"drift_{name}_max_of_bound"] = float(np.max(v))
        out[f"drift_{name}_median_of_bound"] = float(np.median(v))
    return out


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
    profile = drift_profile(s)
    tw = traj.object_twist[-1]
    return {
        "palm_max_moment_Nm": palm_moment,
        "palm_normal_force_at_max_N": palm_fn,
        "palm_moment_over_cone_Nm": palm_excess if np.isfinite(palm_excess) else None,
        "robot_drift_N": res["integrated_momentum"],
        "robot_drift_Nm": res["integrated_angular_momentum"],
        "box_drift_N": res["object_integrated_momentum"],
        "box_drift_Nm": res["object_integrated_angular_momentum"],
        **profile,
        "knot_rate_gap_N": res["momentum_rate"],
        "knot_box_gap_N": res["object_newton_euler"],
        "final_box_speed_mps": float(np.linalg.norm(tw[:3])),
        "final_box_spin_radps": float(np.linalg.norm(tw[3:])),
        "final_robot_speed": float(np.max(np.abs(traj.v[-1]))),
        "duration_s": float(traj.t[-1]),
    }
