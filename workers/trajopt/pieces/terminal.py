"""Terminal piece of problem (10): the goal mode c_K at knot N (``common.end_state``).

Blocks: ``geom:c`` (the geometry of combo c, on when c_K makes that contact anew or
c_{K-1} slides on it),
``goal`` (box centre in goal.region), ``landing`` (a landed box: v_z ≤ 0 and a speed
whose friction stopping distance v²/(2 μ g) fits on the table) and ``spin`` (|ω| ≤
``LANDING_SPIN``). A *placed* box ends at rest (twist_N = 0: the last interval is the
one in which it stops, so at knot N − 1 it already rests on the top); the robot ends at
rest (v_N = 0) unless ``robot_at_rest = false``. Units: [m], [m/s], [rad/s].
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from locoman.common.end_state import LANDING_SPIN, Arrival
from locoman.common.robot import lie
from locoman.workers.trajopt.pieces.base import INF, Piece, Pieces, SequenceBounds
from locoman.workers.trajopt.pieces.contacts import (
    geometry_bounds,
    geometry_rows,
    new_contact,
    slides_into,
)


def build(pcs: Pieces) -> list[Piece]:
    return [terminal(pcs)]


def terminal(pcs: Pieces) -> Piece:
    """Knot N: geometry of c_K's contacts, goal region, landing (v_z ≤ 0, stops on top)."""
    S = pcs.symbols()
    x, P = S["x"], pcs.split_gp(S["gp"])
    q, pose = pcs.knot(x, S["r"])
    rows = [
        (f"geom:{c}", geometry_rows(pcs, k, p, q, pose, P)) for c, (k, p) in enumerate(pcs.combos)
    ]
    vel = lie.quat_to_rot(pose[3:7]) @ x[pcs.xs("twist")][:3]
    stop = ca.dot(vel[:2], vel[:2]) / (2 * P["mu_top"] * 9.81)  # horizontal speed
    lo = P["table_c"][:2] - P["table_h"][:2] + P["box_half"][:2]
    hi = P["table_c"][:2] + P["table_h"][:2] - P["box_half"][:2]
    rows += [
        ("goal", pose[:2]),
        (
            "landing",
            ca.vertcat(
                vel[2],
                hi[0] - pose[0] - stop,
                pose[0] - lo[0] - stop,
                hi[1] - pose[1] - stop,
                pose[1] - lo[1] - stop,
            ),
        ),
        ("spin", x[pcs.xs("twist")][3:]),
    ]
    return pcs.make_piece("terminal", "terminal", ("x",), ("r", "gp"), S, rows)


def bounds(sb: SequenceBounds) -> None:
    """c_K's new contacts, the goal region, the arrival (landing rows or a box at rest)
    and the robot at rest."""
    tr, N, K, prefix = sb.tr, sb.N, sb.K, sb.prefix
    if sb.how is Arrival.PLACED:  # the box is set down at rest
        sb.fix(tr.xcol(N, "twist"))
    if sb.at_rest:
        sb.fix(tr.xcol(N, "v"))
    for c, (name, partner) in enumerate(sb.pcs.combos):
        made = prefix.modes[K][name].partner == partner and new_contact(prefix, K, name)
        if made or slides_into(prefix, K, name, partner):  # a slide ends on its surface
            geometry_bounds(sb, "terminal", N, c)
    g = sb.scenario.goal
    sb.rng("terminal", N, "goal", [g.region_x[0], g.region_y[0]], [g.region_x[1], g.region_y[1]])
    if sb.how is Arrival.LANDED:
        sb.rng("terminal", N, "landing", [-INF, 0, 0, 0, 0], [0, INF, INF, INF, INF])
        spin = LANDING_SPIN / np.sqrt(3.0)  # per component: |ω| ≤ LANDING_SPIN
        sb.rng("terminal", N, "spin", -spin, spin)
