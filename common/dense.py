"""The dense trajectory: a solution of problem (10) resampled at a fixed rate, with torques.

A tracking controller or a simulator reads one row per control step: the robot's q, v,
v̇ and joint torques τ, every active interface's contact flag, wrench and contact point,
the centroidal momentum and the box's pose and twist. ``densify`` evaluates the plan at
any times by the transcription's own rule (docs/trajectory.md, "The dense file"); on
interval i, t ∈ [t_i, t_{i+1}), s = t − t_i:

- q(t) = q_i ⊕ s·v_{i+1} (``pin.integrate``): the semi-implicit Euler path, through every
  knot; the box likewise, pose(t) = pose_i · exp6(s·ν_{i+1});
- v(t) = v_{i+1} and ν(t) = ν_{i+1} for s > 0: that path's own rate (the tracking
  controller's v_ref, ``workers.simulate.controller``); at a knot time, the knot's v_i
  (the rate the path arrives with);
- v̇(t) = a_i = (v_{i+1} − v_i)/dt_i, the wrenches w_{k,i} (and points p_{k,i}) and
  τ_i = rnea(q_i, v_i, a_i) − Σ_k J_kᵀ w_{k,i} (``common.inverse_dynamics``): held over
  the interval, as the transcription holds its wrenches;
- h(t) = h_i + (s/dt_i)(h_{i+1} − h_i): linear, the momentum the held wrenches deliver;
- at t ≥ t_N: the last knot with v̇ = 0 and the hold of c_K (``hold_wrenches``, its
  static torques).

A sample at a knot time therefore returns that knot's stored values exactly. Units: [s],
[m], [rad], [m/s], [rad/s], [N], [N·m]; ``save`` writes ``.npz`` (arrays) or ``.csv``
(one header line of column names, ``columns``).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from locoman.common.errors import TrajectoryError
from locoman.common.inverse_dynamics import plan_torques
from locoman.common.modes import Mode
from locoman.common.robot import RobotModel
from locoman.common.trajectory import Trajectory

#: Most samples one dense file may hold (a bound on --rate times the duration: 10 kHz
#: over 10 s; a sample is ~1.6 kB of arrays for the G1).
MAX_SAMPLES = 100_000
#: The file kinds ``save`` writes.
SUFFIXES = (".npz", ".csv")
_BASE_Q = ("base_x", "base_y", "base_z", "base_qx", "base_qy", "base_qz", "base_qw")
_TWIST = ("vx", "vy", "vz", "wx", "wy", "wz")
_WRENCH = ("fx", "fy", "fz", "mx", "my", "mz")
_POSE = ("x", "y", "z", "qx", "qy", "qz", "qw")
_MOMENTUM = ("h_x", "h_y", "h_z", "k_x", "k_y", "k_z")


@dataclass(frozen=True, eq=False)
class DenseTrajectory:
    """A plan sampled at times ``t`` (S samples, n active interfaces, nj joints).

    Attributes:
        t: sample times [s] (S,), from t_0.
        stage: stage of each sample (S,): k(i) inside interval i, K at and after t_N.
        q: robot configuration (S, nq), pinocchio order (base position [m], quaternion
            x y z w, joints [rad]).
        v: robot velocity (S, nv): base (v [m/s], ω [rad/s]) in the base frame, joints
            [rad/s]; the path's rate v_{i+1} inside interval i, v_i at knot i.
        a: robot acceleration v̇ (S, nv), same frames [m/s², rad/s²].
        tau: joint torques (S, nj) [N·m], ``joint_names`` order.
        contact: (S, n) whether each interface is in contact in the sample's mode.
        wrenches: (S, n, 6) force [N], moment [N·m] about the contact point, world axes,
            on the interface's own body (the contract's convention); zero when free.
        contact_points: (S, n, 3) world contact points [m].
        h: centroidal momentum (S, 6): linear [kg·m/s], angular about the CoM [kg·m²/s].
        object_pose: box centre [m] and quaternion x y z w (S, 7).
        object_twist: box body twist (S, 6): linear [m/s], angular [rad/s].
        joint_names: (nj,) the joints of ``q[:, 7:]``, ``v[:, 6:]`` and ``tau``.
        interfaces: (n,) the active interfaces of ``contact``, ``wrenches``, ``contact_points``.
        modes: (K+1,) text forms c_0..c_K of the stages.
        rate: the sampling rate [Hz]; 0 when sampled at the knots.
    """

    t: np.ndarray
    stage: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    tau: np.ndarray
    contact: np.ndarray
    wrenches: np.ndarray
    contact_points: np.ndarray
    h: np.ndarray
    object_pose: np.ndarray
    object_twist: np.ndarray
    joint_names: tuple[str, ...]
    interfaces: tuple[str, ...]
    modes: tuple[str, ...]
    rate: float

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The ``.npz`` keys: every attribute as a plain array (text as unicode arrays)."""
        out = {}
        for name in self.__dataclass_fields__:
            value = getattr(self, name)
            if isinstance(value, tuple):
                out[name] = np.array(value, dtype=np.str_)
            else:
                out[name] = np.asarray(value)
        return out

    def columns(self) -> tuple[list[str], np.ndarray]:
        """(column names, (S, C) table) of the ``.csv`` file, in the order of docs/trajectory.md."""
        joints, n_s = self.joint_names, len(self.t)
        names = ["t", "stage", *_BASE_Q, *(f"q_{j}" for j in joints)]
        names += [f"base_{c}" for c in _TWIST] + [f"v_{j}" for j in joints]
        names += [f"base_d{c}" for c in _TWIST] + [f"a_{j}" for j in joints]
        names += [f"tau_{j}" for j in joints]
        blocks = [self.t[:, None], self.stage[:, None], self.q, self.v, self.a, self.tau]
        for k, iface in enumerate(self.interfaces):
            names += [f"{iface}_contact", *(f"{iface}_{c}" for c in _WRENCH)]
            names += [f"{iface}_p{c}" for c in "xyz"]
            blocks += [self.contact[:, k, None], self.wrenches[:, k], self.contact_points[:, k]]
        names += [*_MOMENTUM, *(f"box_{c}" for c in _POSE), *(f"box_{c}" for c in _TWIST)]
        blocks += [self.h, self.object_pose, self.object_twist]
        table = np.hstack([np.asarray(b, dtype=float).reshape(n_s, -1) for b in blocks])
        return names, table

    def save(self, path: str | os.PathLike) -> None:
        """Write ``path``: ``.npz`` (``to_arrays``) or ``.csv`` (``columns``, full precision)."""
        suffix = Path(path).suffix.lower()
        if suffix == ".npz":
            with open(path, "wb") as fh:
                np.savez(fh, **self.to_arrays())
        elif suffix == ".csv":
            names, table = self.columns()
            np.savetxt(path, table, delimiter=",", header=",".join(names), comments="", fmt="%.17g")
        else:
            raise TrajectoryError(f"{path}: a dense file ends in one of {', '.join(SUFFIXES)}")


def sample_times(traj: Trajectory, rate: float) -> np.ndarray:
    """t_0 + s/rate for s = 0..⌊T·rate⌋ (T = t_N − t_0), then t_N if the grid misses it [s].

    Raises:
        TrajectoryError: ``rate`` [Hz] not positive and finite, or more than
            ``MAX_SAMPLES`` samples.
    """
    if not (math.isfinite(rate) and rate > 0):
        raise TrajectoryError(f"rate {rate:g} Hz: must be a positive number")
    t0, duration = float(traj.t[0]), float(traj.t[-1] - traj.t[0])
    last = math.floor(duration * rate + 1e-9)
    if last + 2 > MAX_SAMPLES:
        raise TrajectoryError(
            f"rate {rate:g} Hz over {duration:.3g} s: {last + 1} samples, at most {MAX_SAMPLES}"
        )
    t = t0 + np.arange(last + 1) / rate
    if t[-1] < traj.t[-1] - 1e-9:
        t = np.append(t, traj.t[-1])
    t[-1] = traj.t[-1]  # the grid's own last point when T·rate is whole (up to rounding)
    return t


def densify(
    traj: Trajectory, robot: RobotModel, times: np.ndarray | None = None, rate: float = 0.0
) -> DenseTrajectory:
    """The plan at ``times`` [s] (default: the knots) by the module docstring's rule.

    Args:
        traj: the plan (file contract of docs/trajectory.md).
        robot: its robot model (``load_robot(scenario.robot.locked_joints)``).
        times: sample times [s], non-decreasing, none before t_0 (``sample_times``).
        rate: recorded as ``DenseTrajectory.rate`` [Hz] (0: knot samples).
    """
    model = robot.model
    times = np.asarray(traj.t if times is None else times, dtype=float)
    if times.ndim != 1 or np.any(times < traj.t[0]) or np.any(np.diff(times) < 0):
        raise TrajectoryError("dense sample times: expected non-decreasing times from t_0")
    if traj.q.shape[1] != model.nq:
        raise TrajectoryError(
            f"trajectory q has {traj.q.shape[1]} columns, the model nq = {model.nq}"
        )
    sc = traj.scenario_obj()
    modes = [Mode.parse(text, sc) for text in traj.modes]
    flags = np.array([[not m[n].free for n in traj.interfaces] for m in modes], dtype=bool)
    taus, hold_tau = plan_torques(traj, robot)
    n, ni = traj.n_intervals, len(traj.interfaces)
    hold_w = traj.hold_wrenches if len(traj.hold_wrenches) else np.zeros((ni, 6))
    hold_p = traj.hold_points if len(traj.hold_points) else traj.contact_points[-1]
    interval = np.minimum(np.searchsorted(traj.t, times, side="right") - 1, n)
    n_s = len(times)
    out = {
        "q": np.empty((n_s, model.nq)),
        "v": np.empty((n_s, model.nv)),
        "a": np.zeros((n_s, model.nv)),
        "tau": np.empty((n_s, model.nv - 6)),
        "wrenches": np.empty((n_s, ni, 6)),
        "contact_points": np.empty((n_s, ni, 3)),
        "h": np.empty((n_s, 6)),
        "object_pose": np.empty((n_s, 7)),
        "object_twist": np.empty((n_s, 6)),
    }
    stage = np.where(interval >= n, traj.n_stages, traj.mode_index[np.minimum(interval, n - 1)])
    for s, (t, i) in enumerate(zip(times, interval, strict=True)):
        if i >= n:  # the last knot and the hold of c_K
            _knot(out, s, traj, n)
            out["tau"][s] = hold_tau[6:]
            out["wrenches"][s], out["contact_points"][s] = hold_w, hold_p
            continue
        out["tau"][s] = taus[i, 6:]
        out["wrenches"][s], out["contact_points"][s] = traj.wrenches[i], traj.contact_points[i]
        dt, elapsed = traj.dt[i], t - traj.t[i]
        out["a"][s] = (traj.v[i + 1] - traj.v[i]) / dt
        if elapsed == 0.0:  # a knot: its stored values, bit for bit
            _knot(out, s, traj, i)
            continue
        frac = elapsed / dt
        out["q"][s] = pin.integrate(model, traj.q[i], elapsed * traj.v[i + 1])
        out["v"][s] = traj.v[i + 1]
        out["h"][s] = traj.h[i] + frac * (traj.h[i + 1] - traj.h[i])
        nu1 = traj.object_twist[i + 1]
        pose = pin.XYZQUATToSE3(traj.object_pose[i]) * pin.exp6(pin.Motion(elapsed * nu1))
        out["object_pose"][s] = pin.SE3ToXYZQUAT(pose)
        out["object_twist"][s] = nu1
    return DenseTrajectory(
        t=times,
        stage=stage.astype(np.int64),
        contact=flags[stage],
        joint_names=tuple(traj.joint_names or robot.joint_names),
        interfaces=traj.interfaces,
        modes=traj.modes,
        rate=float(rate),
        **out,
    )


def _knot(out: dict, s: int, traj: Trajectory, i: int) -> None:
    """Row ``s`` of the state arrays: knot i's stored values."""
    out["q"][s], out["v"][s], out["h"][s] = traj.q[i], traj.v[i], traj.h[i]
    out["object_pose"][s], out["object_twist"][s] = traj.object_pose[i], traj.object_twist[i]


def export_dense(
    traj: Trajectory, path: str | os.PathLike, rate: float | None = None
) -> DenseTrajectory:
    """Write ``traj`` resampled at ``rate`` [Hz] (None: at its knots) to ``path`` (.npz/.csv).

    The robot model comes from the embedded scenario (``robot.locked_joints``).
    """
    from locoman.common.robot import load_robot

    if Path(path).suffix.lower() not in SUFFIXES:
        raise TrajectoryError(f"{path}: a dense file ends in one of {', '.join(SUFFIXES)}")
    times = None if rate is None else sample_times(traj, rate)
    robot = load_robot(traj.scenario_obj().robot.locked_joints)
    dense = densify(traj, robot, times, rate=rate or 0.0)
    dense.save(path)
    return dense
