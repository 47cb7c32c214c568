"""Where an iterate of problem (10) violates its rows: worst residual per row block.

``violations(problem, x)`` → ``{"piece:block": (worst violation, instance)}``, the
instance being the interval / knot index. Used to read a failed solve or a warm
start (``locoman trajopt --json`` reports the validator's view; this is the NLP's).
Units are the rows' own: [m], [rad], [N], [N·m], [m/s].
"""

from __future__ import annotations

import numpy as np

from locoman.workers.trajopt.pieces.collision import chunk_groups


def violations(problem, x: np.ndarray | None = None, top: int | None = None) -> dict:
    """Worst violation of each (piece, row block) at ``x`` (default: the initial guess)."""
    tr, b = problem.transcription, problem.bounds
    x = b.x0 if x is None else np.asarray(x, dtype=float)
    _, g = tr.residual(x, b.p)
    g = np.array(g).ravel()
    viol = np.maximum(np.maximum(b.lbg - g, g - b.ubg), 0.0)
    out = {}
    for f in tr.fns:
        if f.piece.name == "cost":
            continue
        m = 1 if f.piece.over == "terminal" else tr.instances(f.piece.over)
        for block in f.piece.rows:
            worst, where, row = 0.0, -1, 0
            for j in range(m):
                r = tr.grow(f.piece.name, j, block)
                v = float(np.max(viol[r], initial=0.0))
                if v > worst:
                    worst, where, row = v, j, int(np.argmax(viol[r]))
            if worst > 0:
                key = f"{f.piece.name}:{block}"
                if f.piece.name.startswith("collision"):  # name the pair group
                    chunks = sum(g.piece.name.startswith("collision") for g in tr.fns)
                    group = chunk_groups(tr.pieces, int(f.piece.name[9:]), chunks)[row][0]
                    key += f"[{group[0]}:{group[1]}-{group[2]}]"
                out[key] = (worst, where)
    ranked = sorted(out.items(), key=lambda kv: -kv[1][0])
    return dict(ranked[:top] if top else ranked)
