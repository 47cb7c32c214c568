"""The hold of c_K at knot N: the goal mode's contacts keep the resting robot in balance.

c_K is otherwise entered at the last knot only, so without these rows a goal mode that
lifts a foot or lets go of the box would be a label that no force of the solution
shows. The hold evaluates the ``HOLD_PIECES`` once more, on the virtual interval
(x_N, x_N, u_hold, T_{K−1}/knots) with its own control ``u_hold`` (the last ``nu``
decision variables); their copies are named ``<piece>_hold`` and come after every
other piece's rows in g.

When the robot ends at rest: RNEA(q_N, 0, 0) − Σ Jᵀ w = 0 on the base rows, joints
within effort, the box's Newton–Euler at rest (a placed box), every contact of c_K in
its wrench cone (a ``slide`` contact, at rest, with no tangential force:
``common.sliding``) and every interface c_K frees unloaded. Only rows that do not read
``xb`` are ever switched on: with xa = xb = x_N the lower-triangle Hessian of a piece
would count a mixed (xa, xb) term once on the diagonal.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from locoman.common.end_state import Arrival
from locoman.workers.trajopt.constants import WRENCH_BOUND
from locoman.workers.trajopt.pieces.base import INF, Pieces, SequenceBounds
from locoman.workers.trajopt.pieces.dynamics import effort

#: pieces evaluated once more at the last knot for the hold of c_K (``u_hold``)
HOLD_PIECES = ("dynamics", "rnea", "contacts")


def build(pcs: Pieces) -> list:
    """No pieces of its own: the hold re-uses ``HOLD_PIECES``' functions (``hold_fns``)."""
    return []


def hold_fns(fns: list) -> list:
    """The hold's copies (same compiled functions, ``over = "hold"``) of ``fns``'
    ``HOLD_PIECES`` (``derivatives.PieceFns``), in ``fns``' order."""
    return [
        dataclasses.replace(
            f, piece=dataclasses.replace(f.piece, name=f"{f.piece.name}_hold", over="hold")
        )
        for f in fns
        if f.piece.name in HOLD_PIECES
    ]


def initial_hold(pcs: Pieces, U: np.ndarray) -> np.ndarray:
    """Guess of u_hold: the last interval's wrenches, at rest (clipped to c_K's bounds)."""
    hold = U[-1].copy()
    hold[pcs.us("a")], hold[pcs.us("acc")], hold[pcs.us("ab")] = 0.0, 0.0, 0.0
    return hold


def bounds(sb: SequenceBounds) -> None:
    """u_hold: a = acc = ab = 0, the wrenches of c_K's contacts bounded, every other zero; the
    rows (module docstring) when the robot ends at rest. A landed box still moves: its
    rows stay off and neither its support nor the robot leans on it."""
    sc, tr, K, how = sb.scenario, sb.tr, sb.K, sb.how
    sb.fix(tr.hcol("a"))
    sb.fix(tr.hcol("acc"))
    sb.fix(tr.hcol("ab"))
    for k, name in enumerate(sc.active):
        c = tr.hcol("w", k)
        st = sb.prefix.modes[K][name]
        box = sc.interface(name).body == "object" or (
            not st.free and sc.interface(st.partner).body == "object"
        )
        if not sb.at_rest or st.free or (box and how is Arrival.LANDED):
            sb.fix(c)
        else:
            sb.lbx[c], sb.ubx[c] = -WRENCH_BOUND, WRENCH_BOUND
    if not sb.at_rest:
        return
    tau = effort(sb)
    sb.eq("rnea_hold", 0, "rnea_base")
    sb.rng("rnea_hold", 0, "torque", -tau, tau)
    if how is Arrival.PLACED:
        sb.eq("dynamics_hold", 0, "newton_euler")
    for c, (name, partner) in enumerate(sb.pcs.combos):
        on_box = sc.interface(name).body == "object"
        st = sb.prefix.modes[K][name]
        if st.partner != partner or (on_box and how is Arrival.LANDED):
            continue
        if st.type == "slide":  # at rest a slide contact carries no friction (v_t = 0)
            sb.rng("contacts_hold", 0, f"wrench:{c}", 0.0, INF, idx=slice(1, None))
            sb.eq("contacts_hold", 0, f"tangent:{c}")
        else:
            sb.rng("contacts_hold", 0, f"wrench:{c}", 0.0, INF)
