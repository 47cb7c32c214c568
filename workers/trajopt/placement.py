"""Warm start of a carry that sets the box down on the table: up, over, down.

Joint-space interpolation between problem (8)'s grasp and placing configurations
moves a held box in a straight-ish line, through the table's front edge; the exact
box–table rows of problem (10) then start deep in a local infeasibility. Here the
box centre of such a stage (held, off any support, and on the table in the next
mode) rises first to ``CLEARANCE`` above its final height, moves over at that height
and comes down at the end, so its bottom never dips below the tabletop while it is
over the table; its rotation follows the geodesic. The robot follows knot by knot by
IK (``throw.release_configuration``) with the holding palms fixed on the box and the
standing contacts fixed in the world. Units: [m], [s].
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from locoman.common.scenario import Scenario
from locoman.workers.trajopt.throw import holders, release_configuration

#: Height [m] above the box's final centre height at which it crosses to the table.
CLEARANCE = 0.05
#: Fractions of the stage: the rise ends, the move over starts and the descent starts.
RISE_END, OVER_START, DOWN_START = 0.4, 0.35, 0.75


def _ease(u: float) -> float:
    u = min(max(u, 0.0), 1.0)
    return u * u * (3.0 - 2.0 * u)


def box_path(start: pin.SE3, end: pin.SE3, s: float) -> pin.SE3:
    """Box pose at stage fraction s ∈ [0, 1]: up to the clearance, over, down."""
    p0, p1 = start.translation, end.translation
    z_top = max(p0[2], p1[2]) + CLEARANCE
    if s < DOWN_START:
        z = p0[2] + (z_top - p0[2]) * _ease(s / RISE_END)
    else:
        z = z_top + (p1[2] - z_top) * _ease((s - DOWN_START) / (1.0 - DOWN_START))
    xy = p0[:2] + (p1[:2] - p0[:2]) * _ease((s - OVER_START) / (1.0 - OVER_START))
    M = start * pin.exp6(pin.log6(start.inverse() * end) * _ease(s))
    M.translation = np.array([*xy, z])
    return M


def onto_table(scenario: Scenario, prefix, k: int) -> bool:
    """Whether stage k carries the box (held, no support) to a mode with it on the table."""
    hands, _, support = holders(scenario, prefix.modes[k])
    nxt = prefix.modes[k + 1]
    return (
        bool(hands)
        and not support
        and any(
            not st.free
            and scenario.interface(st.interface).body == "object"
            and scenario.interface(st.partner).body == "table"
            for st in nxt.states
        )
    )


def shape_placements(
    scenario: Scenario, prefix, model, qref, oref, knots: int, skip=()
) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """{stage k: (q (knots+1, nq), box pose (knots+1, 7))} for every placing carry."""
    data = model.createData()
    out = {}
    for k in range(prefix.depth):
        if k in skip or not onto_table(scenario, prefix, k):
            continue
        hands, stand, _ = holders(scenario, prefix.modes[k])
        j0, j1 = k * knots, (k + 1) * knots
        start, end = pin.XYZQUATToSE3(oref[j0]), pin.XYZQUATToSE3(oref[j1])
        pin.framesForwardKinematics(model, data, qref[j0])
        fids = {n: model.getFrameId(scenario.interface(n).frame) for n in hands + stand}
        grasp = {fids[n]: start.inverse() * data.oMf[fids[n]] for n in hands}
        feet = {fids[n]: pin.SE3(data.oMf[fids[n]]) for n in stand}
        q = np.asarray(qref[j0], dtype=float).copy()
        qs, poses = [q.copy()], [np.asarray(oref[j0], dtype=float)]
        for j in range(1, knots + 1):
            M = box_path(start, end, j / knots)
            guess = pin.interpolate(model, q, qref[j0 + j], 0.5)
            q, _ = release_configuration(
                model, guess, {**{f: M * g for f, g in grasp.items()}, **feet}, iters=60
            )
            qs.append(q)
            poses.append(pin.SE3ToXYZQUAT(M))
        out[k] = (np.array(qs), np.array(poses))
    return out
