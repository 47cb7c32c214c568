"""Warm start of a throw: where the box lands, how long it flies, how it leaves the hands.

Problem (8) only says that a release and a landing configuration exist; it knows
no velocities, so its release pose may hold the box tilted (a tilted box cannot
land flat with |ω| ≤ ``common.end_state.LANDING_SPIN``) and its landing point may sit at the
near edge of X_goal (a steep arc). For a flight stage k (nothing touches the box)
preceded by a holding stage k−1, this module picks

* the landing point in X_goal and the flight time T_k [s] of the ballistic arc
  p(t) = p_rel + v₀ t + ½ g t² that needs the smallest release speed |v₀| [m/s]
  while the box clears the table's front edge, lands with v_z ≤ 0 and slides to a
  stop on the top (v_x² / (2 μ g) within the remaining top);
* a release configuration: the kinematic one, moved by damped least-squares IK
  (pinocchio) so that the box keeps its landing orientation in the hands' grasp of
  c_{k−1} and the feet stay where they stand;
* the carrying stage itself (``track_hold``): the box leaves the hands at v₀ on a
  straight lift, the robot follows it by IK knot by knot.

Units: [m], [rad], [s], [m/s].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from locoman.common.geometry import table_box
from locoman.common.robot.body import GRAVITY
from locoman.common.scenario import Scenario

#: Clearance [m] the arc keeps above the table's front edge.
EDGE_CLEARANCE = 0.05
#: Damping of the IK least squares.
DAMPING = 1e-3
#: Duration of the carry to a release = CARRY_FACTOR × lift [m] / release speed [m/s]
#: (the two-handed throw, 2026-12-16: 4 → 218 + 58 iterations, 6 → 204 + 68, 8 → 339 + 83).
CARRY_FACTOR = 4.0


@dataclass(frozen=True)
class Flight:
    """A ballistic flight: release and landing centre [m], duration [s], v₀ [m/s]."""

    p_release: np.ndarray
    p_land: np.ndarray
    duration: float
    v0: np.ndarray

    @property
    def speed(self) -> float:
        """Release speed |v₀| [m/s]."""
        return float(np.linalg.norm(self.v0))


def release_candidates(p, rise: float = 0.5, step: float = 0.05):
    """Release centres [m] to try: problem (8)'s and higher / nearer the table."""
    p = np.asarray(p, dtype=float)
    for dz in np.arange(0.0, rise + 1e-9, step):
        for dx in (0.0, 0.05, -0.05):
            yield p + np.array([dx, 0.0, dz])


def _arc_ok(scenario: Scenario, p0, v0, T, half) -> bool:
    """Box bottom above the table (plus clearance) wherever its footprint overlaps it."""
    c, h = table_box(scenario)
    for t in np.linspace(0.0, T, 25)[1:-1]:
        p = p0 + v0 * t + 0.5 * GRAVITY * t * t
        over = (
            p[0] + half[0] > c[0] - h[0] - 0.2 * EDGE_CLEARANCE
            and p[0] - half[0] < c[0] + h[0]
            and abs(p[1]) - half[1] < c[1] + h[1]
        )
        if over and p[2] - half[2] < 2 * c[2] + EDGE_CLEARANCE * (t < T * 0.8):
            return False
    return True


def plan_flight(
    scenario: Scenario, p_release, half, z_land: float, mu: float, durations=None
) -> Flight | None:
    """The landing point in X_goal and flight time [s] (from ``durations`` if given)
    of least release speed, or None if no arc clears the table."""
    lo, hi = scenario.trajopt.stage_duration
    c, h = table_box(scenario)
    gx, gy = scenario.goal.region_x, scenario.goal.region_y
    p0 = np.asarray(p_release, dtype=float)
    y = float(np.clip(p0[1], *gy))
    best = None
    for x in np.linspace(gx[0], gx[1], 24):
        for T in np.linspace(max(lo, 0.15), hi, 40) if durations is None else durations:
            p1 = np.array([x, y, z_land])
            v0 = (p1 - p0) / T - 0.5 * GRAVITY * T
            vland = v0 + GRAVITY * T
            # the box lands wholly on the top with room to slide to a stop either way
            # (the terminal rows of problem (10))
            room = min(
                c[0] + h[0] - half[0] - x,
                x - (c[0] - h[0] + half[0]),
                c[1] + h[1] - half[1] - abs(y),
            )
            if vland[2] > 0 or vland[:2] @ vland[:2] / (2 * mu * -GRAVITY[2]) > room:
                continue
            if not _arc_ok(scenario, p0, v0, T, half):
                continue
            if best is None or v0 @ v0 < best.speed**2:
                best = Flight(p0, p1, float(T), v0)
    return best


def _frame_error(model, data, fid: int, target: pin.SE3):
    J = pin.getFrameJacobian(model, data, fid, pin.LOCAL)
    err = pin.log6(data.oMf[fid].inverse() * target).vector
    return J, err


def release_configuration(
    model, q_guess, targets: dict[int, pin.SE3], iters: int = 200, tol: float = 1e-5
) -> tuple[np.ndarray, float]:
    """Damped least-squares IK [rad]: every frame id of ``targets`` at its pose."""
    data = model.createData()
    q = np.asarray(q_guess, dtype=float).copy()
    lo, hi = model.lowerPositionLimit[7:], model.upperPositionLimit[7:]
    err_norm = np.inf
    for _ in range(iters):
        pin.computeJointJacobians(model, data, q)
        pin.framesForwardKinematics(model, data, q)
        rows = [_frame_error(model, data, fid, M) for fid, M in targets.items()]
        J = np.vstack([r[0] for r in rows])
        e = np.concatenate([r[1] for r in rows])
        err_norm = float(np.max(np.abs(e)))
        if err_norm < tol:
            break
        dq = J.T @ np.linalg.solve(J @ J.T + DAMPING * np.eye(len(e)), e)
        q = pin.integrate(model, q, np.clip(dq, -0.2, 0.2))
        q[7:] = np.clip(q[7:], lo, hi)
    return q, err_norm


def holders(scenario: Scenario, mode) -> tuple[list[str], list[str], bool]:
    """(hands on the box, other robot contacts, whether the box rests on a support)."""
    hands, stand, support = [], [], False
    for n in scenario.active:
        st, iface = mode[n], scenario.interface(n)
        if st.free:
            continue
        if iface.body == "object":
            support = True
        elif scenario.interface(st.partner).body == "object":
            hands.append(n)
        else:
            stand.append(n)
    return hands, stand, support


def track_hold(
    model,
    q_grasp,
    box_grasp: pin.SE3,
    box_release: pin.SE3,
    v0,
    T: float,
    knots: int,
    hands: dict,
    stand: dict,
):
    """Knots 0..knots of the stage that carries the box to its release.

    The box centre runs p_g + (3s² − 2s³)(p_r − p_g) + T s⁴(s − 1) v₀ (it leaves at
    v₀ [m/s]), its rotation along the geodesic; at each knot the robot follows by IK
    from the previous knot (``hands``: frame id → pose in the box frame, ``stand``:
    frame id → world pose), so the holding and standing contacts stick exactly.
    Returns (q (knots+1, nq), box pose (knots+1, 7)).
    """
    q = np.asarray(q_grasp, dtype=float).copy()
    d = pin.log6(box_grasp.inverse() * box_release)
    dp = box_release.translation - box_grasp.translation
    qs, poses = [], []
    for j in range(knots + 1):
        s = j / knots
        h01 = s * s * (3.0 - 2.0 * s)
        M = box_grasp * pin.exp6(d * h01)
        M.translation = box_grasp.translation + h01 * dp + T * s**4 * (s - 1.0) * v0
        targets = {fid: M * rel for fid, rel in hands.items()}
        q, _ = release_configuration(model, q, {**targets, **stand}, iters=60)
        qs.append(q)
        poses.append(pin.SE3ToXYZQUAT(M))
    return np.array(qs), np.array(poses)


def shape_throws(
    scenario: Scenario, prefix, configs, model, T, flying, free_T: bool = True, knots: int = 8
):
    """Throw-ready configurations, durations [s] and knot velocities for the warm start.

    Returns ``(configs, T, vel, paths)``; ``vel[k] = (robot v (nv,) [rad/s], box v (3,)
    [m/s])`` at the start of stage k (a release); ``paths[k − 1]`` = the carrying
    stage's knots (``track_hold``). Stages that are not a held-then-flown pair
    keep problem (8)'s configurations. With ``free_T=False`` the flight keeps T[k].
    """
    configs, T, vel, paths = list(configs), np.array(T, dtype=float), {}, {}
    lo, hi = scenario.trajopt.stage_duration
    half = np.array(scenario.box.size) / 2
    data = model.createData()
    for k in flying:
        if k == 0 or k - 1 in flying or k + 1 >= len(configs):
            continue
        hands, stand, support = holders(scenario, prefix.modes[k - 1])
        if not hands or support:
            continue
        (q_g, o_g), (q_r, o_r), (q_l, o_l) = configs[k - 1], configs[k], configs[k + 1]
        land = [
            prefix.modes[k + 1][n]
            for n in scenario.active
            if scenario.interface(n).body == "object" and not prefix.modes[k + 1][n].free
        ]
        mu = scenario.interface(land[0].partner).friction if land else 1e3
        pin.framesForwardKinematics(model, data, q_g)
        M_g = pin.XYZQUATToSE3(np.asarray(o_g, dtype=float))
        R_land = pin.XYZQUATToSE3(np.asarray(o_l, dtype=float)).rotation
        ids = {n: model.getFrameId(scenario.interface(n).frame) for n in hands + stand}
        stand_at = {ids[n]: pin.SE3(data.oMf[ids[n]]) for n in stand}
        best = None
        for p_rel in release_candidates(o_r[:3]):
            M_r = pin.SE3(R_land, p_rel)
            targets = {ids[n]: M_r * M_g.inverse() * data.oMf[ids[n]] for n in hands}
            _, err = release_configuration(model, q_r, {**targets, **stand_at})
            if err > 1e-3:  # the grasp cannot hold the box there
                continue
            flight = plan_flight(
                scenario, p_rel, half, float(o_l[2]), mu, None if free_T else [T[k]]
            )
            if flight is not None and (best is None or flight.speed < best[0].speed):
                best = (flight, M_r)
        if best is None:
            continue
        flight, M_r = best
        if free_T:
            T[k] = flight.duration
            lift = np.linalg.norm(flight.p_release - np.asarray(o_g[:3]))
            T[k - 1] = np.clip(CARRY_FACTOR * lift / flight.speed, lo, hi)
        rel = {ids[n]: M_g.inverse() * data.oMf[ids[n]] for n in hands}
        qs, poses = track_hold(model, q_g, M_g, M_r, flight.v0, T[k - 1], knots, rel, stand_at)
        dt = T[k - 1] / knots
        v = pin.difference(model, qs[-2], qs[-1]) / dt
        configs[k] = (qs[-1], poses[-1])
        configs[k + 1] = (q_l, np.concatenate([flight.p_land, np.asarray(o_l[3:], float)]))
        vel[k] = (v, flight.v0)
        paths[k - 1] = (qs, poses)
    return configs, T, vel, paths
