"""Scene checks: no penetration (coal) and the goal X_goal at the last knot.

Collision: at every knot, coal signed distances over ``collision_pairs()`` minus the
pairs that touch by design (``common.contact_rules.exempt_pairs`` with the contacts
of the knot's previous and current mode; at knot N − 1 also the contacts of a foot
c_K puts down while the robot ends at rest, ``common.end_state.settling``), plus the
exact box–table distance unless the box rests on the table. Goal (problem (10),
``common.end_state``): c_K puts the goal interface on its partner and one of
``goal.support`` in contact; the box bottom lies on that surface, upright, centre in
``goal.region_x/region_y``. A *placed* box (held in c_{K-1}) is at rest; a *landed*
one does not move up, its horizontal speed v stops on the surface (v²/(2 μ g) ≤ the
distance left to the far edge along v) and it spins at most ``LANDING_SPIN``. The
robot is at rest unless ``robot_at_rest = false``.
"""

from __future__ import annotations

import numpy as np

from locoman.common.contact_rules import exempt_pairs, touching
from locoman.common.end_state import LANDING_SPIN, Arrival, arrival, settling
from locoman.common.geometry import passive_patch, table_box
from locoman.common.robot import coal_distances, collision_pairs
from locoman.common.robot.primitives import coal_box_distance
from locoman.workers.validate.contacts import _opposed_angle
from locoman.workers.validate.kinematics import Scene, pose_matrix
from locoman.workers.validate.report import Recorder


def check_collision(s: Scene, rec: Recorder) -> None:
    """Minimum signed distance [m] over every non-exempt pair and knot."""
    sc, traj, model = s.scenario, s.traj, s.robot.model
    pairs = collision_pairs(spheres=s.robot.collision)
    center, half = table_box(sc)
    box_half = np.asarray(sc.box.size) / 2
    masks: dict = {}
    settle = settling(s.modes, sc)
    for i in range(traj.n_intervals + 1):
        prev, cur = s.mode_at_knot(i)
        touch = frozenset(touching(prev, cur) | (settle if i == traj.n_intervals - 1 else set()))
        if touch not in masks:
            keep = ~exempt_pairs(sc, s.robot, pairs, set(touch))
            masks[touch] = tuple(p for p, k in zip(pairs, keep, strict=True) if k)
        live = masks[touch]
        pose = traj.object_pose[i]
        d = coal_distances(model, traj.q[i], pose, box_half, center, half, live, s.robot.collision)
        if len(d):
            j = int(np.argmin(d))
            rec.add("collision", d[j], f"knot {i}, {live[j].a} vs {live[j].b}")
        on_table = any(sc.interface(p).body == "table" for _, p in touch)
        if not on_table:
            table_pose = np.concatenate([center, [0.0, 0.0, 0.0, 1.0]])
            rec.add(
                "collision",
                coal_box_distance(pose, box_half, table_pose, half),
                f"knot {i}, box vs table",
            )
    rec.touch("collision")


def _remaining(x: np.ndarray, u: np.ndarray, half: tuple[float, float]) -> float:
    """Distance [m] from x (2-D, inside the rectangle ±half) to its edge along unit u."""
    out = np.inf
    for a in range(2):
        if abs(u[a]) > 1e-12 and np.isfinite(half[a]):
            out = min(out, (np.sign(u[a]) * half[a] - x[a]) / u[a])
    return max(float(out), 0.0)


def check_goal(s: Scene, rec: Recorder) -> None:
    """X_goal at knot N: bottom on the goal surface, upright, in the region,
    no upward velocity, and a horizontal speed that friction stops on the surface."""
    sc, traj = s.scenario, s.traj
    goal, n = sc.goal, traj.n_intervals
    last = s.modes[-1]
    if last[goal.interface].partner != goal.partner:
        rec.fail("goal_mode", f"c_K has {last[goal.interface].format()}, not {goal.partner}")
    else:
        rec.touch("goal_mode")
    if all(last[name].free for name in goal.support):
        rec.fail("goal_support", f"none of {list(goal.support)} is in contact in c_K")
    else:
        rec.touch("goal_support")
    pa, Ra = s.interface_frame(goal.interface, n)
    pp, Rp = s.interface_frame(goal.partner, n)
    d = Rp.T @ (pa - pp)
    rec.add("goal_surface", abs(d[2]), f"knot {n}")
    rec.add("goal_upright", _opposed_angle(Ra[:, 2], Rp[:, 2]), f"knot {n}")
    x = traj.object_pose[n, :3]
    (x0, x1), (y0, y1) = goal.region_x, goal.region_y
    rec.add("goal_region", max(x0 - x[0], x[0] - x1, y0 - x[1], x[1] - y1, 0.0), f"box at {x[:2]}")
    if goal.robot_at_rest:
        rec.add("robot_rest", np.max(np.abs(traj.v[n])), f"knot {n}")
    rec.touch("robot_rest")
    if arrival(s.modes, sc) is Arrival.PLACED:  # the landing checks do not apply
        rec.add("goal_rest", np.max(np.abs(traj.object_twist[n])), f"knot {n} (placed)")
        for check in ("goal_spin", "goal_velocity", "goal_stopping"):
            rec.touch(check)
        return
    rec.touch("goal_rest")
    spin = float(np.linalg.norm(traj.object_twist[n, 3:]))
    rec.add("goal_spin", max(spin - LANDING_SPIN, 0.0), f"knot {n}, |ω| = {spin:.3g} rad/s")
    vel = pose_matrix(traj.object_pose[n]) @ traj.object_twist[n, :3]  # world ṗ [m/s]
    vp = Rp.T @ vel
    rec.add("goal_velocity", max(vp[2], 0.0), f"knot {n}, v_n = {vp[2]:.3g} m/s")
    speed = float(np.linalg.norm(vp[:2]))
    stop = 0.0
    if speed > 0.0:
        mu = sc.interface(goal.partner).friction
        g = float(np.linalg.norm(s.gravity))
        centre = (Rp.T @ (x - pp))[:2]
        left = _remaining(centre, vp[:2] / speed, passive_patch(sc, sc.interface(goal.partner)))
        stop = speed**2 / (2.0 * mu * g) - left
    rec.add("goal_stopping", max(stop, 0.0), f"knot {n}, speed {speed:.3g} m/s")
