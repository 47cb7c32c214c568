"""Cost piece of problem (10): the running cost φ of eq. (10), one row per interval.

Its rows are no constraints (no bounds); ``transcription`` sums them over the
intervals and adds the minimum-time term w_T Σ T_k.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from locoman.common.robot.body import GRAVITY
from locoman.workers.trajopt.pieces.base import Piece, Pieces
from locoman.workers.trajopt.pieces.dynamics import external_wrench


def build(pcs: Pieces) -> list[Piece]:
    return [cost(pcs)]


def cost(pcs: Pieces) -> Piece:
    """φ of eq. (10): w_reg·dt·(|a|²/100 + |ŵ|² + |acc|²/100) + w_post·|dq_joints|²
    + w_mom·dt·|e/s|², e = Δh/dt − (Σf + Mg; Σ(p−c)×f + τ) [N, N·m], s = 1e-3·M·g.

    The last term replaces the centroidal rows as hard equalities: with the RNEA base
    rows enforced, e depends on the motion only (the two discretisations of the
    momentum balance differ by O(dt·|v|·|a|)) and its gradient vanishes at rest, so
    as an equality (or a tight range) it is degenerate and IPOPT stalls
    (docs/trajopt.md). As a penalty it keeps e well inside the validator's
    ``momentum_rate`` tolerance s.
    """
    S = pcs.symbols()
    xa, xb, u, dt, P = S["xa"], S["xb"], S["u"], S["dt"], pcs.split_gp(S["gp"])
    a, acc = u[pcs.us("a")], u[pcs.us("acc")]
    wn = u[pcs.nv : pcs.nv + 6 * len(pcs.active)]
    dqj = xa[pcs.xs("dq")][6:]
    w_reg, w_post, w_mom = P["weights"][0], P["weights"][1], P["weights"][2]
    qa, pose_a = pcs.knot(xa, S["ra"])
    F, T, _ = external_wrench(pcs, qa, pose_a, pcs.wrenches(u), P)
    e = (xb[pcs.xs("h")] - xa[pcs.xs("h")]) / dt - ca.vertcat(F, T)
    s = 1e-3 * pcs.robot.mass * float(np.linalg.norm(GRAVITY))
    c = (
        w_reg * dt * (ca.dot(a, a) / 100 + ca.dot(wn, wn) + ca.dot(acc, acc) / 100)
        + w_post * ca.dot(dqj, dqj)
        + w_mom * dt * ca.dot(e, e) / s**2
    )
    return pcs.make_piece(
        "cost", "interval", ("xa", "xb", "u", "dt"), ("ra", "gp"), S, [("cost", c)]
    )


def bounds(sb) -> None:
    """The cost has no bounds."""
