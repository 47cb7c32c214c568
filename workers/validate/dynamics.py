"""Dynamics checks: integration, centroidal momentum, RNEA, torque/joint limits and the
box's Newton–Euler equations, all with pinocchio numerics (docs/trajectory.md, eq. 10).

Semi-implicit Euler over interval i (dt_i = t[i+1] − t[i]):
a_i = (v_{i+1} − v_i)/dt_i, q_{i+1} = q_i ⊕ dt_i v_{i+1}; the box: acc_i = (ν_{i+1} −
ν_i)/dt_i, pose_{i+1} = pose_i · exp6(dt_i ν_{i+1}). The wrenches are constant over an
interval, so the momentum change of robot and box from knot to knot is their impulse
(the integrated balances, judged); the knot-wise balances with the finite-difference
accelerations then carry the scheme's truncation and are reported only.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from locoman.common.inverse_dynamics import balance_base, mass_matrix
from locoman.common.momentum import box_integrated_residual, integrated_residual
from locoman.workers.validate.kinematics import Scene, pose_matrix
from locoman.workers.validate.report import Recorder


def _quat_gap(a, b) -> float:
    """Component gap between two quaternions up to sign (q and −q are one rotation)."""
    return float(min(np.max(np.abs(a - b)), np.max(np.abs(a + b))))


def check_integration(s: Scene, rec: Recorder) -> None:
    """q_{i+1} = pin.integrate(q_i, dt_i v_{i+1}) and pose_{i+1} = pose_i·exp6(dt_i ν_{i+1})."""
    traj, model = s.traj, s.robot.model
    for i, dt in enumerate(traj.dt):
        q_next = pin.integrate(model, traj.q[i], dt * traj.v[i + 1])
        gap = max(
            float(np.max(np.abs(q_next[:3] - traj.q[i + 1, :3]))),
            _quat_gap(q_next[3:7], traj.q[i + 1, 3:7]),
            float(np.max(np.abs(q_next[7:] - traj.q[i + 1, 7:]), initial=0.0)),
        )
        rec.add("integration_q", gap, f"interval {i}")
        M = pin.XYZQUATToSE3(traj.object_pose[i]) * pin.exp6(
            pin.Motion(dt * traj.object_twist[i + 1])
        )
        pose = pin.SE3ToXYZQUAT(M)
        gap = max(
            float(np.max(np.abs(pose[:3] - traj.object_pose[i + 1, :3]))),
            _quat_gap(pose[3:7], traj.object_pose[i + 1, 3:7]),
        )
        rec.add("integration_object", gap, f"interval {i}")


def check_momentum(s: Scene, rec: Recorder) -> None:
    """h_i = A_G(q_i) v_i; the integrated balance (h_{i+1} − h_i)/dt_i = (Σf + Mg;
    Σ (p − c_i)×f + τ) over the robot's interfaces (wrenches on the robot, moments about
    their contact points), judged by ``integrated_momentum`` [N] and
    ``integrated_angular_momentum`` [N·m] (``common.end_state.drift_bounds``); and the
    knot-wise reading ḣ(q_i, v_i, a_i) − the same wrenches, a_i = (v_{i+1} − v_i)/dt_i,
    reported as ``momentum_rate`` (pinocchio's centroidal momentum rate: the truncation
    of the first-order scheme, O(dt·|v|·|a|), not a force on the robot).
    """
    traj, model = s.traj, s.robot.model
    data = model.createData()
    weight = s.robot.mass * s.gravity
    for i in range(traj.n_intervals + 1):
        rec.add("centroidal_momentum", np.max(np.abs(traj.h[i] - s.hg[i])), f"knot {i}")
    for i, dt in enumerate(traj.dt):
        force, moment = weight.copy(), np.zeros(3)
        for name in s.robot_interfaces:
            w, p = s.wrench(i, name), s.point(i, name)
            force += w[:3]
            moment += np.cross(p - s.com[i], w[:3]) + w[3:]
        total = np.concatenate([force, moment])
        a = (traj.v[i + 1] - traj.v[i]) / dt
        dh = pin.computeCentroidalMomentumTimeVariation(model, data, traj.q[i], traj.v[i], a)
        rate = np.concatenate([dh.linear, dh.angular])
        rec.add("momentum_rate", np.max(np.abs(rate - total)), f"interval {i}")
        drift = integrated_residual(traj.h[i], traj.h[i + 1], dt, total)
        rec.add("integrated_momentum", np.max(np.abs(drift[:3])), f"interval {i}")
        rec.add("integrated_angular_momentum", np.max(np.abs(drift[3:])), f"interval {i}")


def joint_torques(s: Scene, i: int) -> np.ndarray:
    """τ_i = rnea(q_i, v_i, ã_i) − Σ_k J_k(q_i)ᵀ w_{k,i} [N, N·m] (nv): ã_i is a_i =
    (v_{i+1} − v_i)/dt_i with the base acceleration that zeroes the floating-base rows
    (``common.inverse_dynamics.balance_base``), so the joint rows are the torques that
    give the plan's joint accelerations under its wrenches."""
    traj, model = s.traj, s.robot.model
    data = model.createData()
    a = (traj.v[i + 1] - traj.v[i]) / traj.dt[i]
    tau = np.array(pin.rnea(model, data, traj.q[i], traj.v[i], a))
    for name in s.robot_interfaces:
        tau -= s.jac[i][name].T @ s.wrench(i, name)
    return balance_base(mass_matrix(model, data, traj.q[i]), tau)[0]


def record_torques(
    s: Scene, rec: Recorder, tau: np.ndarray, where: str, prefix: str = "", base: bool = True
) -> None:
    """Record τ's floating-base rows (``rnea_base``, when ``base``) and its joint rows
    against ``model.effortLimit`` (``torque_limit``), the names prefixed by ``prefix``."""
    limit = np.asarray(s.robot.model.effortLimit)[6:]
    if base:
        rec.add(f"{prefix}rnea_base", np.max(np.abs(tau[:6])), where)
    ratio = np.abs(tau[6:]) / limit
    j = int(np.argmax(ratio))
    rec.add(
        f"{prefix}torque_limit",
        max(ratio[j] - 1.0, 0.0),
        f"{where}, {s.robot.joint_names[j]} ({tau[6 + j]:.3g} N·m)",
    )


def check_rnea(s: Scene, rec: Recorder) -> None:
    """The joint rows of τ_i (``joint_torques``) stay within ``model.effortLimit``."""
    for i in range(s.traj.n_intervals):
        record_torques(s, rec, joint_torques(s, i), f"interval {i}", base=False)


def check_limits(s: Scene, rec: Recorder) -> None:
    """Joint positions within [lower, upper] and speeds within ``velocityLimit``."""
    model, traj, names = s.robot.model, s.traj, s.robot.joint_names
    lo, hi = np.asarray(model.lowerPositionLimit)[7:], np.asarray(model.upperPositionLimit)[7:]
    vmax = np.asarray(model.velocityLimit)[6:]
    for i in range(traj.n_intervals + 1):
        qj, vj = traj.q[i, 7:], traj.v[i, 6:]
        over = np.maximum(qj - hi, lo - qj)
        j = int(np.argmax(over))
        rec.add("joint_position", max(over[j], 0.0), f"knot {i}, {names[j]}")
        over = np.abs(vj) - vmax
        j = int(np.argmax(over))
        rec.add("joint_velocity", max(over[j], 0.0), f"knot {i}, {names[j]}")


def object_wrenches(s: Scene, i: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """(wrench, point) acting on the box in interval i: its own interfaces' wrenches
    and −w_k for each robot interface k in contact with a box face."""
    mode = s.modes[int(s.traj.mode_index[i])]
    return box_wrenches(s, mode, lambda n: s.wrench(i, n), lambda n: s.point(i, n))


def box_wrenches(s: Scene, mode, wrench, point) -> list[tuple[np.ndarray, np.ndarray]]:
    """(wrench, point) on the box in ``mode``, from the accessors ``wrench(name)`` and
    ``point(name)``: the box's own interfaces' wrenches and −w of every robot interface
    on a box face."""
    sc, out = s.scenario, []
    for name in s.traj.interfaces:
        iface = sc.interface(name)
        if iface.body == "object":
            out.append((wrench(name), point(name)))
        elif iface.body == "robot":
            st = mode[name]
            if not st.free and sc.interface(st.partner).body == "object":
                out.append((-wrench(name), point(name)))
    return out


def check_object(s: Scene, rec: Recorder) -> None:
    """The box's integrated balance over interval i in the world frame, judged:
    (m(R v)_{i+1} − m(R v)_i)/dt_i = Σf + mg, ((R I ω)_{i+1} − (R I ω)_i)/dt_i =
    Σ(τ + (p − x_i)×f); and its Newton–Euler at knot i with the finite-difference
    acceleration, body frame about the centre, m(v̇ + ω×v) = Rᵀ(Σf + mg),
    Iω̇ + ω×Iω = RᵀΣ(τ + (p − x)×f), reported as ``object_newton_euler`` (the
    scheme's truncation: R(Δω × v) per interval for a spinning box)."""
    traj, box = s.traj, s.scenario.box
    m, inertia = box.mass, np.diag(box.inertia)
    for i, dt in enumerate(traj.dt):
        pose, nu = traj.object_pose[i], traj.object_twist[i]
        acc = (traj.object_twist[i + 1] - nu) / dt
        R = pose_matrix(pose)
        force, moment = m * s.gravity, np.zeros(3)
        for w, p in object_wrenches(s, i):
            force = force + w[:3]
            moment = moment + w[3:] + np.cross(p - pose[:3], w[:3])
        v, om = nu[:3], nu[3:]
        r_f = m * (acc[:3] + np.cross(om, v)) - R.T @ force
        r_t = inertia @ acc[3:] + np.cross(om, inertia @ om) - R.T @ moment
        rec.add("object_newton_euler", np.max(np.abs(np.concatenate([r_f, r_t]))), f"interval {i}")
        # integrated balance, world frame: the box's momentum change against the impulse
        after = (pose_matrix(traj.object_pose[i + 1]), traj.object_twist[i + 1])
        dp, dl = box_integrated_residual(m, inertia, (R, nu), after, dt, force, moment)
        rec.add("object_integrated_momentum", np.max(np.abs(dp)), f"interval {i}")
        rec.add("object_integrated_angular_momentum", np.max(np.abs(dl)), f"interval {i}")
