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

Pieces: ``collision0`` … (the groups split into ``N_COLLISION_CHUNKS`` knot pieces,
so each compiles quickly) and ``separation`` (the plane rows), at knots 1..N; a
sequence exempts the groups that touch by design and switches the plane rows off
while the box rests on the table. Units: [m].
"""

from __future__ import annotations

import itertools

import casadi as ca
import numpy as np

from locoman.common.contact_rules import exempt_pairs, touching
from locoman.common.end_state import Arrival, settling
from locoman.common.geometry import table_box
from locoman.common.robot import lie
from locoman.workers.trajopt.constants import SOFTMIN_BETA
from locoman.workers.trajopt.pieces.base import INF, Piece, Pieces, SequenceBounds

#: Clearance [m] of every collision pair not in contact (the validator requires ≥ 0).
COLLISION_MARGIN = 0.002
#: knot pieces the collision groups are split into (each compiled on its own)
N_COLLISION_CHUNKS = 2
CORNERS = np.array(list(itertools.product((-1.0, 1.0), repeat=3)))  # (8, 3) signs


def build(pcs: Pieces) -> list[Piece]:
    chunks = [collision_piece(pcs, c, N_COLLISION_CHUNKS) for c in range(N_COLLISION_CHUNKS)]
    return [*chunks, separation_piece(pcs)]


def collision_groups(pcs: Pieces) -> list[tuple[tuple, np.ndarray, np.ndarray]]:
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


def chunk_groups(pcs: Pieces, chunk: int, n_chunks: int) -> list:
    """The groups of chunk ``chunk`` of ``n_chunks`` (``collision_groups``' order)."""
    groups = collision_groups(pcs)
    n = len(groups)
    return groups[chunk * n // n_chunks : (chunk + 1) * n // n_chunks]


def collision_piece(pcs: Pieces, chunk: int, n_chunks: int) -> Piece:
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


def separation_piece(pcs: Pieces) -> Piece:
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


def bounds(sb: SequenceBounds) -> None:
    """Knots j ≥ 1: every group ≥ ``COLLISION_MARGIN`` except those touching by design
    (``common.contact_rules.touching`` of the stages meeting at j; at knot N − 1 also
    those of a foot c_K puts down, ``common.end_state.settling``); the separating plane
    (box corners ≥ the margin, table corners ≥ 0, |n|² ≤ 1) unless the box rests on the
    table there. The plane at knot 0 is fixed with x_0."""
    sc, pcs, tr, N, n, K = sb.scenario, sb.pcs, sb.tr, sb.N, sb.n, sb.K
    cidx = {cb: c for c, cb in enumerate(pcs.combos)}
    chunks = [f.piece.name for f in tr.fns if f.piece.name.startswith("collision")]
    sigs = [
        np.array([g[2] for g in chunk_groups(pcs, ch, len(chunks))]) for ch in range(len(chunks))
    ]
    still = {"robot", "object"} <= sb.resting  # knot N repeats knot N − 1 (fewer exemptions)
    settle = settling(sb.prefix.modes, sc)  # at rest, q_{N-1} = q_N touches them
    for j in range(1, N if still else N + 1):
        cur = sb.prefix.modes[j // n if j < N else K]
        prev = sb.prefix.modes[(j - 1) // n]
        touch = touching(prev, cur) | (settle if j == N - 1 else set())
        on = [cidx[t] for t in touch if t in cidx]
        for ch, name in enumerate(chunks):
            exempt = sigs[ch][:, on].any(axis=1) if on else np.zeros(len(sigs[ch]), bool)
            rows = sb.rows(name, j, "collision")
            sb.lbg[rows] = np.where(exempt, -INF, COLLISION_MARGIN)
        on_table = any(
            sc.interface(a).body == "object" and sc.interface(b).body == "table"
            for a, b in touching(prev, cur)
        )
        # a placed box stops in the last interval: at knot N − 1 it already rests where
        # c_K's contact puts it at knot N (twist_N = 0), so the plane rows would be
        # degenerate there (eight corners on one plane); the terminal geometry holds it
        set_down = sb.how is Arrival.PLACED and j == N - 1
        if not (on_table or set_down):
            sb.rng("separation", j, "box", COLLISION_MARGIN, INF)
            sb.rng("separation", j, "table", 0.0, INF)
        sb.rng("separation", j, "normal", -INF, 1.0)
    # the plane at knot 0 is fixed (x_0 is); a plane no row uses elsewhere stays free
    # (holding those fixed too took the lift 267 instead of 181 iterations)
    sb.fix(tr.xcol(0, "plane"), initial_plane(sc, sb.ws.oref[0]))


def initial_plane(sc, pose) -> np.ndarray:
    """The guess of the separating plane for a box at ``pose`` (``separating_plane``)."""
    table_c, table_h = table_box(sc)
    half = np.asarray(sc.box.size) / 2
    return separating_plane(pose, half, table_c, table_h)
