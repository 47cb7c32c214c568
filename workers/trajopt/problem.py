"""Per-sequence numbers of problem (10): bounds, parameters and initial guess.

``sequence_bounds(tr, scenario, sequence, ws)`` fills lbx/ubx with the bounds every
sequence shares — the fixed start x_init, joint position and speed limits, zero
wrench on the interfaces a stage frees, T_k ∈ [T_min, T_max] — and lets every piece
(``workers.trajopt.pieces``) switch on its own rows and bound its own variables for the
sequence; a row no piece switches on keeps bounds ±inf and stays out of the NLP IPOPT
sees (``solver_cache``). The parameters are the per-knot references and the scenario's
numbers; the initial guess is the warm start, clipped to the bounds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from locoman.common.modes import Prefix
from locoman.common.scenario import Scenario
from locoman.workers.trajopt.constants import WRENCH_BOUND, WRENCH_SCALE
from locoman.workers.trajopt.pieces import SequenceBounds, set_bounds
from locoman.workers.trajopt.pieces.collision import initial_plane
from locoman.workers.trajopt.pieces.hold import initial_hold
from locoman.workers.trajopt.transcription import Transcription
from locoman.workers.trajopt.warmstart import WarmStart


@dataclass
class Bounds:
    """lbx, ubx, lbg, ubg, p and x0 of one sequence."""

    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    p: np.ndarray
    x0: np.ndarray


def sequence_bounds(tr: Transcription, scenario: Scenario, prefix: Prefix, ws: WarmStart) -> Bounds:
    """Bounds, parameters and x0 for ``prefix`` on the transcription ``tr``."""
    sb = SequenceBounds(tr, scenario, prefix, ws)
    _variable_bounds(sb)
    set_bounds(sb)
    pcs, N = tr.pieces, tr.N
    ref = np.hstack([ws.qref, ws.oref])
    p = pcs.layout.pack_p(N, ref, pcs.global_params(scenario), scenario.trajopt.w_time)
    X = np.zeros((N + 1, pcs.nx))
    X[:, pcs.xs("v")], X[:, pcs.xs("h")], X[:, pcs.xs("twist")] = ws.v, ws.h, ws.twist
    X[0, :] = 0.0
    X[:, pcs.xs("plane")] = [initial_plane(scenario, o) for o in ws.oref]
    U = np.zeros((N, pcs.nu))
    U[:, pcs.us("a")], U[:, pcs.us("acc")] = ws.a, ws.acc
    U[:, pcs.us("ab")] = ws.a[:, :6]
    for k in range(len(scenario.active)):
        U[:, pcs.us("w", k)] = ws.wrenches[:, k] / WRENCH_SCALE
    x0 = tr.pack(X, U, ws.durations, initial_hold(pcs, U))
    x0 = np.clip(x0, sb.lbx, sb.ubx)
    return Bounds(sb.lbx, sb.ubx, sb.lbg, sb.ubg, p, x0)


def _variable_bounds(sb: SequenceBounds) -> None:
    """Joint position and speed limits at every knot, x_0 = x_init (zero offsets from
    the reference, at rest), a free interface's wrench = 0 and T_k within
    ``stage_duration``."""
    tr, model, ws, scenario = sb.tr, sb.model, sb.ws, sb.scenario
    qlo, qhi = model.lowerPositionLimit[7:], model.upperPositionLimit[7:]
    vmax = model.velocityLimit[6:]
    for j in range(tr.N + 1):
        c = tr.xcol(j, "dq")[6:]
        sb.lbx[c], sb.ubx[c] = qlo - ws.qref[j, 7:], qhi - ws.qref[j, 7:]
        c = tr.xcol(j, "v")[6:]
        sb.lbx[c], sb.ubx[c] = -vmax, vmax
    for name in ("dq", "v", "h", "dobj", "twist"):
        sb.fix(tr.xcol(0, name))
    for i in range(tr.N):
        mode = sb.prefix.modes[i // tr.knots]
        for k, name in enumerate(scenario.active):
            c = tr.ucol(i, "w", k)
            if mode[name].free:
                sb.fix(c)
            else:
                sb.lbx[c], sb.ubx[c] = -WRENCH_BOUND, WRENCH_BOUND
    sb.lbx[tr.tcol()], sb.ubx[tr.tcol()] = scenario.trajopt.stage_duration
