"""Cost piece of problem (10): the running cost φ of eq. (10), one row per interval.

Its rows are no constraints (no bounds); ``transcription`` sums them over the
intervals and adds the minimum-time term w_T Σ T_k.
"""

from __future__ import annotations

import casadi as ca

from locoman.workers.trajopt.pieces.base import Piece, Pieces


def build(pcs: Pieces) -> list[Piece]:
    return [cost(pcs)]


def cost(pcs: Pieces) -> Piece:
    """φ of eq. (10): w_reg·dt·(|a|²/100 + |ŵ|² + |acc|²/100) + w_post·|dq_joints|².

    The dynamics' base acceleration ``ab`` is not weighted: the RNEA base rows fix it.
    """
    S = pcs.symbols()
    xa, u, dt, P = S["xa"], S["u"], S["dt"], pcs.split_gp(S["gp"])
    a, acc = u[pcs.us("a")], u[pcs.us("acc")]
    wn = u[pcs.nv : pcs.nv + 6 * len(pcs.active)]
    dqj = xa[pcs.xs("dq")][6:]
    w_reg, w_post = P["weights"][0], P["weights"][1]
    c = w_reg * dt * (ca.dot(a, a) / 100 + ca.dot(wn, wn) + ca.dot(acc, acc) / 100) + w_post * (
        ca.dot(dqj, dqj)
    )
    return pcs.make_piece("cost", "interval", ("xa", "u", "dt"), ("ra", "gp"), S, [("cost", c)])


def bounds(sb) -> None:
    """The cost has no bounds."""
