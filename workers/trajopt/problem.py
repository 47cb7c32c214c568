"""Per-sequence numbers of problem (10): bounds, parameters and initial guess.

``build(scenario, sequence, configurations)`` picks the cached ``Transcription`` for
K = depth and fills lbx/ubx (fixed start x_init, joint limits, speed limits, zero
wrench on free interfaces, T_k ∈ [T_min, T_max]) and lbg/ubg, which switch each
row block on or off for the sequence (an off row has bounds ±inf):

* every interval: semi-implicit Euler, RNEA base rows = 0, joint torques within the
  URDF effort limits, box Newton–Euler (the knot-wise balances), and the integrated
  momentum balances of the robot ((h_{i+1} − h_i)/dt_i vs the wrenches) and of the box
  within ``BOUND_MARGIN`` of ``common.end_state.drift_bounds``;
* every knot i ≥ 1: h_i = A_G(q_i) v_i, collision distance ≥ ``COLLISION_MARGIN``
  except the pairs touching by design (``common.contact_rules.exempt_pairs``; at knot
  N − 1 also those of a foot c_K puts down, ``common.end_state.settling``), and the
  box–table separating plane (exact; off while the box rests on the table);
* contact (interface, partner) of stage k: sticking over every interval of the stage
  (so a kept contact stays fixed across the transition, eq. 9a), geometry (on the
  partner's plane, normals opposed, inside the patch) at the stage's first knot if
  the contact is new, and the contact wrench cone of the interface's own patch
  (friction, f_n ≥ 0, CoP, torsion) over the stage's intervals — palms included;
* terminal knot N (``common.end_state``): new contacts of c_K, box centre in
  goal.region; a *placed* box is at rest (twist_N = 0: the last interval is the one in
  which it stops, so at knot N − 1 it already rests on the top), a *landed* one has v_z ≤ 0,
  a speed whose friction stopping distance v²/(2 μ g) fits on the table and
  |ω| ≤ ``LANDING_SPIN``; the robot is at rest (v_N = 0) unless ``robot_at_rest = false``;
* the hold of c_K at knot N (when the robot ends at rest): the goal mode's own contacts
  keep the resting robot (and a placed box) in equilibrium — RNEA(q_N, 0, 0) − Σ Jᵀ w =
  0 on the base rows, joints within effort, the box's Newton–Euler at rest, every
  contact of c_K in its wrench cone and every interface c_K frees unloaded. c_K is
  otherwise entered at the last knot only, so without this a goal mode that lifts a
  foot or lets go of the box would be a label that no force of the solution shows.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from common.contact_rules import patch_limits, touching
from common.end_state import LANDING_SPIN, Arrival, arrival, drift_bounds, settling
from common.geometry import table_box
from common.modes import Prefix
from common.robot.body import GRAVITY
from common.scenario import Scenario
from workers.trajopt.collision_rows import separating_plane
from workers.trajopt.constants import BOUND_MARGIN, WRENCH_SCALE
from workers.trajopt.transcription import Transcription
from workers.trajopt.warmstart import WarmStart

#: Clearance [m] of every collision pair not in contact (the validator requires ≥ 0).
COLLISION_MARGIN = 0.002
INF = np.inf


@dataclass
class Bounds:
    """lbx, ubx, lbg, ubg, p and x0 of one sequence."""

    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    p: np.ndarray
    x0: np.ndarray


def _new_contact(prefix: Prefix, k: int, name: str) -> bool:
    """Whether ``name``'s contact in c_k is new (not a kept sticking contact of c_{k-1})."""
    cur = prefix.modes[k][name]
    if cur.free or k == 0:
        return False
    prev = prefix.modes[k - 1][name]
    return not (prev == cur and cur.type == "stick")


def sequence_bounds(tr: Transcription, scenario: Scenario, prefix: Prefix, ws: WarmStart) -> Bounds:
    """Bounds, parameters and x0 for ``prefix`` on the transcription ``tr``."""
    pcs, N, n, K = tr.pieces, tr.N, tr.knots, tr.K
    model = pcs.robot.model
    lbx, ubx = np.full(tr.nvar, -INF), np.full(tr.nvar, INF)
    lbg, ubg = np.full(tr.ng, -INF), np.full(tr.ng, INF)

    def eq(piece, m, block, value=0.0):
        r = tr.grow(piece, m, block)
        lbg[r], ubg[r] = value, value

    def rng(piece, m, block, lo, hi, idx=None):
        r = tr.grow(piece, m, block)
        r = r if idx is None else r[idx]
        lbg[r], ubg[r] = lo, hi

    # variables ----------------------------------------------------------------
    qlo, qhi = model.lowerPositionLimit[7:], model.upperPositionLimit[7:]
    vmax = model.velocityLimit[6:]
    for j in range(N + 1):
        c = tr.xcol(j, "dq")[6:]
        lbx[c], ubx[c] = qlo - ws.qref[j, 7:], qhi - ws.qref[j, 7:]
        c = tr.xcol(j, "v")[6:]
        lbx[c], ubx[c] = -vmax, vmax
    for name in ("dq", "v", "h", "dobj", "twist"):
        c = tr.xcol(0, name)
        lbx[c] = ubx[c] = 0.0
    how = arrival(prefix.modes, scenario)
    if how is Arrival.PLACED:  # the box is set down at rest
        lbx[tr.xcol(N, "twist")] = ubx[tr.xcol(N, "twist")] = 0.0
    if scenario.goal.robot_at_rest:
        lbx[tr.xcol(N, "v")] = ubx[tr.xcol(N, "v")] = 0.0
    for i in range(N):
        mode = prefix.modes[i // n]
        for k, name in enumerate(scenario.active):
            c = tr.ucol(i, "w", k)
            if mode[name].free:
                lbx[c] = ubx[c] = 0.0
            else:
                lbx[c], ubx[c] = -20.0, 20.0
    lbx[tr.tcol()], ubx[tr.tcol()] = scenario.trajopt.stage_duration
    at_rest = scenario.goal.robot_at_rest  # statics is the rule of a body at rest
    lbx[tr.hcol("a")] = ubx[tr.hcol("a")] = 0.0
    lbx[tr.hcol("acc")] = ubx[tr.hcol("acc")] = 0.0
    for k, name in enumerate(scenario.active):
        c = tr.hcol("w", k)
        st = prefix.modes[K][name]
        # a landed box still slides: neither its support nor the robot leans on it
        box = scenario.interface(name).body == "object" or (
            not st.free and scenario.interface(st.partner).body == "object"
        )
        if not at_rest or st.free or (box and how is Arrival.LANDED):
            lbx[c] = ubx[c] = 0.0
        else:
            lbx[c], ubx[c] = -20.0, 20.0
    # interval rows ---------------------------------------------------------------
    effort = model.effortLimit[6:]
    g0 = float(np.linalg.norm(GRAVITY))
    fr, mr = drift_bounds(pcs.robot.mass * g0)
    fb, mb = drift_bounds(scenario.box.mass * g0)
    robot_drift = BOUND_MARGIN * np.array([fr] * 3 + [mr] * 3)
    box_drift = BOUND_MARGIN * np.array([fb] * 3 + [mb] * 3)
    for i in range(N):
        for block in ("int_q", "int_v", "int_obj", "int_twist", "newton_euler"):
            eq("dynamics", i, block)
        rng("dynamics", i, "centroidal", -robot_drift, robot_drift)
        rng("dynamics", i, "box_balance", -box_drift, box_drift)
        eq("rnea", i, "rnea_base")
        rng("rnea", i, "torque", -effort, effort)
    for j in range(1, N + 1):
        eq("momentum", j, "momentum")
    # contacts -----------------------------------------------------------------------
    # bodies that do not move over the last interval (v_N = 0 or ν_N = 0, or fixed)
    resting = (
        {"floor", "table"}
        | ({"robot"} if scenario.goal.robot_at_rest else set())
        | ({"object"} if how is Arrival.PLACED else set())
    )
    for c, (name, partner) in enumerate(pcs.combos):
        px, py = patch_limits(scenario, name, partner)
        # over the last interval a contact between two resting bodies is kept by the
        # integration rows already; its sticking rows would only repeat them (LICQ)
        implied = {scenario.interface(name).body, scenario.interface(partner).body} <= resting
        for i in range(N):
            k = i // n
            st = prefix.modes[k][name]
            if st.partner != partner:
                continue
            if st.type == "stick" and not (implied and i == N - 1):  # row 6: cos θ ≥ 0.5
                rng("contacts", i, f"stick:{c}", [0.0] * 6 + [0.5], [0.0] * 6 + [INF])
            rng("contacts", i, f"wrench:{c}", 0.0, INF)
            if i == k * n and _new_contact(prefix, k, name):
                _geometry(tr, lbg, ubg, "contacts", i, c, px, py)
        if prefix.modes[K][name].partner == partner and _new_contact(prefix, K, name):
            _geometry(tr, lbg, ubg, "terminal", N, c, px, py)
    # the hold of c_K (the module docstring); a landed box still moves: its rows stay off
    if at_rest:
        eq("rnea_hold", 0, "rnea_base")
        rng("rnea_hold", 0, "torque", -effort, effort)
        if how is Arrival.PLACED:
            eq("dynamics_hold", 0, "newton_euler")
        for c, (name, partner) in enumerate(pcs.combos):
            on_box = scenario.interface(name).body == "object"
            if prefix.modes[K][name].partner == partner and not (on_box and how is Arrival.LANDED):
                rng("contacts_hold", 0, f"wrench:{c}", 0.0, INF)
    # collision ------------------------------------------------------------------------
    cidx = {cb: c for c, cb in enumerate(pcs.combos)}
    chunks = [f.piece.name for f in tr.fns if f.piece.name.startswith("collision")]
    sigs = [
        np.array([g[2] for g in pcs.chunk_groups(ch, len(chunks))]) for ch in range(len(chunks))
    ]
    still = {"robot", "object"} <= resting  # knot N repeats knot N − 1 (fewer exemptions)
    settle = settling(prefix.modes, scenario)  # at rest, q_{N-1} = q_N touches them
    for j in range(1, N if still else N + 1):
        cur = prefix.modes[j // n if j < N else K]
        prev = prefix.modes[(j - 1) // n]
        touch = touching(prev, cur) | (settle if j == N - 1 else set())
        on = [cidx[t] for t in touch if t in cidx]
        for ch, name in enumerate(chunks):
            exempt = sigs[ch][:, on].any(axis=1) if on else np.zeros(len(sigs[ch]), bool)
            rows = tr.grow(name, j, "collision")
            lbg[rows] = np.where(exempt, -INF, COLLISION_MARGIN)
        on_table = any(
            scenario.interface(a).body == "object" and scenario.interface(b).body == "table"
            for a, b in touching(prev, cur)
        )
        # a placed box stops in the last interval: at knot N − 1 it already rests where
        # c_K's contact puts it at knot N (twist_N = 0), so the plane rows would be
        # degenerate there (eight corners on one plane); the terminal geometry holds it
        set_down = how is Arrival.PLACED and j == N - 1
        if not (on_table or set_down):
            rng("separation", j, "box", COLLISION_MARGIN, INF)
            rng("separation", j, "table", 0.0, INF)
        rng("separation", j, "normal", -INF, 1.0)
    # terminal -------------------------------------------------------------------------
    g = scenario.goal
    rng("terminal", N, "goal", [g.region_x[0], g.region_y[0]], [g.region_x[1], g.region_y[1]])
    if how is Arrival.LANDED:
        rng("terminal", N, "landing", [-INF, 0, 0, 0, 0], [0, INF, INF, INF, INF])
        spin = LANDING_SPIN / np.sqrt(3.0)  # per component: |ω| ≤ LANDING_SPIN
        rng("terminal", N, "spin", -spin, spin)
    # parameters and initial guess ---------------------------------------------------
    ref = np.hstack([ws.qref, ws.oref])
    p = pcs.layout.pack_p(N, ref, pcs.global_params(scenario), scenario.trajopt.w_time)
    X = np.zeros((N + 1, pcs.nx))
    X[:, pcs.xs("v")], X[:, pcs.xs("h")], X[:, pcs.xs("twist")] = ws.v, ws.h, ws.twist
    X[0, :] = 0.0
    table_c, table_h = table_box(scenario)
    half = np.asarray(scenario.box.size) / 2
    X[:, pcs.xs("plane")] = [separating_plane(o, half, table_c, table_h) for o in ws.oref]
    U = np.zeros((N, pcs.nu))
    U[:, pcs.us("a")], U[:, pcs.us("acc")] = ws.a, ws.acc
    for k in range(len(scenario.active)):
        U[:, pcs.us("w", k)] = ws.wrenches[:, k] / WRENCH_SCALE
    # the plane at knot 0 is fixed (x_0 is); a plane no row uses elsewhere stays free
    # (holding those fixed cost the lift 267 instead of 181 iterations, the throw 370/338)
    c = tr.xcol(0, "plane")
    lbx[c] = ubx[c] = X[0, pcs.xs("plane")]
    hold = U[N - 1].copy()  # the last interval's wrenches, at rest (clipped to c_K below)
    hold[pcs.us("a")], hold[pcs.us("acc")] = 0.0, 0.0
    x0 = tr.pack(X, U, ws.durations, hold)
    x0 = np.clip(x0, lbx, ubx)
    return Bounds(lbx, ubx, lbg, ubg, p, x0)


def _geometry(tr, lbg, ubg, piece, m, c, px, py):
    r = tr.grow(piece, m, f"geom:{c}")
    lbg[r[:3]], ubg[r[:3]] = 0.0, 0.0
    lbg[r[3]], ubg[r[3]] = -px, px
    lbg[r[4]], ubg[r[4]] = -py, py
    lbg[r[5]], ubg[r[5]] = -INF, -0.5
