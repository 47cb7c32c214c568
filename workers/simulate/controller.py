"""The tracking controller: the plan's inverse-dynamics torques plus joint-space PD.

At every MuJoCo step (1 kHz) each joint's actuator applies

    τ_j = τ_ff,j(t) + k_p,j (q_ref,j(t) − q_j) + k_v,j (v_ref,j(t) − q̇_j),

clamped to the URDF effort limit. The reference follows the plan's integration rule
(semi-implicit Euler, docs/trajectory.md) on interval i, t ∈ [t_i, t_{i+1}):

- q_ref(t) = q_i ⊕ (t − t_i)·v_{i+1}: the scheme's own path between knots, which passes
  through every knot;
- v_ref(t) = v_{i+1}: that path's rate;
- τ_ff(t) = τ_i = rnea(q_i, v_i, a_i) − Σ_k J_k(q_i)ᵀ w_{k,i}, joint rows: the torque the
  plan's wrenches and accelerations imply at knot i, held over interval i as the plan
  holds its wrenches. It carries the palms' squeeze on the box and the legs' share of
  the weight; the PD terms only correct the error the engine's own contact model and
  the plan's discretisation leave. ``common.inverse_dynamics.plan_torques`` computes
  them (the dense export reads the same function).

After the plan's end the reference holds q_N with v_ref = 0 and the hold torques of c_K
(the plan's ``hold_wrenches``: the goal mode's static equilibrium).

Gains. Stiffness is set per joint from its effort limit: k_p = effort / 0.25 rad (a
quarter radian of error alone saturates the motor; legs 352–556 N·m/rad, arms 100,
wrists 20), damping k_v = 2·ζ·√(k_p·I_j) with ζ = 1 and I_j the joint's diagonal entry
of the mass matrix at the standing pose (critically damped about the joint alone,
with a floor of 0.5 N·m·s/rad). The velocity term is integrated implicitly by MuJoCo
(``implicitfast``), so the stiff, light wrist joints stay stable at 1 kHz.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from locoman.common.inverse_dynamics import plan_torques
from locoman.common.robot import RobotModel
from locoman.common.trajectory import Trajectory

#: Error [rad] at which the stiffness alone reaches the effort limit.
SATURATING_ERROR = 0.25
#: Damping ratio of each joint's PD about its own inertia.
DAMPING_RATIO = 1.0
#: Smallest damping [N·m·s/rad].
MIN_DAMPING = 0.5


def default_gains(robot: RobotModel) -> dict[str, tuple[float, float]]:
    """Joint name → (k_p [N·m/rad], k_v [N·m·s/rad]) (module docstring)."""
    model = robot.model
    data = model.createData()
    M = pin.crba(model, data, robot.q_standing)
    out = {}
    for j, name in enumerate(robot.joint_names):
        kp = float(model.effortLimit[6 + j]) / SATURATING_ERROR
        inertia = float(M[6 + j, 6 + j])
        kv = max(2.0 * DAMPING_RATIO * np.sqrt(kp * inertia), MIN_DAMPING)
        out[name] = (kp, kv)
    return out


@dataclass(frozen=True)
class Reference:
    """The controller's reference on the simulation grid (one row per step).

    Attributes:
        t: step times [s] (n,).
        q: robot configuration per step (n, nq), pinocchio order.
        v: robot velocity per step (n, nv).
        tau: feedforward torque per step (n, nv) [N·m] (joint rows used).
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray


def reference(traj: Trajectory, robot: RobotModel, dt: float, settle: float) -> Reference:
    """The reference of the module docstring sampled every ``dt`` [s] over the plan and
    ``settle`` [s] after it."""
    model = robot.model
    taus, hold = plan_torques(traj, robot)
    t_end = float(traj.t[-1])
    n = int(round((t_end - traj.t[0] + settle) / dt)) + 1
    t = traj.t[0] + dt * np.arange(n)
    interval = np.searchsorted(traj.t, t, side="right") - 1
    interval = np.minimum(interval, traj.n_intervals)
    q = np.empty((n, model.nq))
    v = np.zeros((n, model.nv))
    tau = np.empty((n, model.nv))
    for s in range(n):
        i = interval[s]
        if i >= traj.n_intervals:
            q[s], tau[s] = traj.q[-1], hold
            continue
        v[s] = traj.v[i + 1]
        q[s] = pin.integrate(model, traj.q[i], (t[s] - traj.t[i]) * traj.v[i + 1])
        tau[s] = taus[i]
    return Reference(t=t, q=q, v=v, tau=tau)
