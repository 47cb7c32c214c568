"""Collision pieces of problem (10): grouped soft-min distances and the box–table plane.

Robot spheres against the box, the table and the floor, the arms against the body
and each other, and the box's sample points against the floor are grouped by (kind,
body groups, exemption signature); each group is one soft-min row
d_g = −logsumexp(−β d)/β ≤ min d (≥ the margin keeps every pair of the group apart).

The box against the table is exact instead (two convex boxes are disjoint iff a
plane separates their corners): each knot carries a plane (n [3], b [m]) as
decision variables, with n·c_j − b ≥ margin for the box's eight corners, b − n·t_j ≥ 0
for the table's eight corners and |n|² ≤ 1, so the box keeps at least ``margin`` from
the table wherever the rows hold — exactly what the validator's box–box distance asks.
Units: [m].
"""

from __future__ import annotations

import itertools

import casadi as ca
import numpy as np

from common.contact_rules import exempt_pairs
from common.robot import lie
from workers.trajopt.constants import SOFTMIN_BETA

CORNERS = np.array(list(itertools.product((-1.0, 1.0), repeat=3)))  # (8, 3) signs


def collision_groups(pcs) -> list[tuple[tuple, np.ndarray, np.ndarray]]:
    """Pairs (without the box–table samples) grouped by (kind, body groups, exemption
    signature): (key, pair indices, sig) with ``sig[c]`` = the group touches by design
    when combo c is in contact, so a whole group is switched at once."""
    sig = np.array(
        [exempt_pairs(pcs.scenario, pcs.robot, pcs.pairs, {cb}) for cb in pcs.combos]
    ).T  # (pairs, combos)
    group = {sp.name: sp.group for sp in pcs.coll.spheres}
    keys: dict[tuple, list[int]] = {}
    for j, pr in enumerate(pcs.pairs):
        if pr.kind == "object_table":  # the separating plane handles the box vs the table
            continue
        key = (
            pr.kind,
            group.get(pr.a, "object"),
            group.get(pr.b, pr.b),
            tuple(bool(v) for v in sig[j]),
        )
        keys.setdefault(key, []).append(j)
    return [(k, np.array(v), np.array(k[3], dtype=bool)) for k, v in keys.items()]


def chunk_groups(pcs, chunk: int, n_chunks: int) -> list:
    groups = collision_groups(pcs)
    n = len(groups)
    return groups[chunk * n // n_chunks : (chunk + 1) * n // n_chunks]


def collision_piece(pcs, chunk: int, n_chunks: int):
    """Soft-min signed distance [m] of each pair group (one chunk of the groups) at a knot."""
    S = pcs.symbols()
    P = pcs.split_gp(S["gp"])
    q, pose = pcs.knot(S["x"], S["r"])
    groups = chunk_groups(pcs, chunk, n_chunks)
    idx = np.concatenate([g[1] for g in groups])
    dist = pcs.coll.distance_function([pcs.pairs[j] for j in idx], name=f"to_coll{chunk}")
    d = dist(q, pose, P["box_half"], P["table_c"], P["table_h"])
    rows, o = [], 0
    for _, members, _ in groups:
        dj = d[o : o + len(members)]
        o += len(members)
        rows.append(dj if dj.shape[0] == 1 else -ca.logsumexp(-SOFTMIN_BETA * dj) / SOFTMIN_BETA)
    return pcs.make_piece(
        f"collision{chunk}", "knot", ("x",), ("r", "gp"), S, [("collision", ca.vertcat(*rows))]
    )


def box_corners(pose, half):
    """The box's eight corners (8 × 3) [m] at ``pose`` (CasADi or numpy)."""
    if isinstance(pose, np.ndarray):
        import pinocchio as pin

        M = pin.XYZQUATToSE3(pose)
        return M.translation + (CORNERS * np.asarray(half)) @ M.rotation.T
    R = lie.quat_to_rot(pose[3:7])
    return [pose[:3] + R @ (ca.DM(s) * half) for s in CORNERS]


def separation_piece(pcs):
    """Knot rows: box corners n·c − b (≥ margin), table corners b − n·t (≥ 0), |n|² (≤ 1)."""
    S = pcs.symbols()
    x, P = S["x"], pcs.split_gp(S["gp"])
    _, pose = pcs.knot(x, S["r"])
    plane = x[pcs.xs("plane")]
    n, b = plane[:3], plane[3]
    box = ca.vertcat(*[ca.dot(n, c) - b for c in box_corners(pose, P["box_half"])])
    table = ca.vertcat(*[b - ca.dot(n, P["table_c"] + ca.DM(s) * P["table_h"]) for s in CORNERS])
    return pcs.make_piece(
        "separation",
        "knot",
        ("x",),
        ("r", "gp"),
        S,
        [("box", box), ("table", table), ("normal", ca.dot(n, n))],
    )


def separating_plane(pose: np.ndarray, half, table_c, table_h) -> np.ndarray:
    """(n, b) of the widest gap over the table's and the box's face normals (initial guess)."""
    import pinocchio as pin

    bc = box_corners(np.asarray(pose, dtype=float), half)
    tc = np.asarray(table_c) + CORNERS * np.asarray(table_h)
    axes = np.vstack([np.eye(3), pin.XYZQUATToSE3(np.asarray(pose, dtype=float)).rotation.T])
    best, out = -np.inf, np.array([0.0, 0.0, 1.0, 0.0])
    for a in (*axes, *-axes):
        gap = (bc @ a).min() - (tc @ a).max()
        if gap > best:
            best = gap
            out = np.array([*a, 0.5 * ((bc @ a).min() + (tc @ a).max())])
    return out
