"""Contact piece of problem (10): sticking, contact geometry and the contact wrench cone.

Every contact — a sole on the floor, the box bottom on a support, a palm on a box
face — obeys the contact wrench cone of its own patch (half extents h_x, h_y in its
frame): friction cone about the partner's normal, f_n ≥ 0, centre of pressure inside
the patch (|m_x| ≤ h_y f_n, |m_y| ≤ h_x f_n) and torsion |m_z| ≤ ``TORSION``·μ·min(h)·f_n
(``common.contact_rules``). A palm pushes and rubs; it is not glued to the box.

One instance per interval holds, per combo c (interface, partner), the blocks
``stick:c`` (relative pose kept from knot i to i + 1, and cos θ ≥ 0.5), ``geom:c``
(on the partner's plane, normals opposed, inside the patch, at knot i) and
``wrench:c``; a sequence switches on those of the contacts its stages make.

A combo the scenario allows to ``slide`` has two more blocks: ``slide:c``, Coulomb's
sliding friction f_t − (−μ f_n v_t/√(‖v_t‖² + ε²)) = 0 with v_t the slip from knot i to
i + 1 over dt_i (``common.sliding``), and ``tangent:c``, f_t itself (the hold of c_K,
where a slide contact rests: f_t = 0). In a ``slide`` stage the geometry holds at every
knot (the contact slides on the surface, neither into nor off it), the friction-cone row
of ``wrench:c`` is off (the sliding rows imply ‖f_t‖ < μ f_n) and its other rows stay.
A scenario without a ``slide`` contact builds none of this: its pieces are unchanged.
Units: [m], [s], [N], [N·m].
"""

from __future__ import annotations

import casadi as ca

from locoman.common.contact_rules import TORSION, patch_limits
from locoman.common.modes import Prefix
from locoman.common.sliding import offset, sliding_force, slip_velocity
from locoman.workers.kinematic.surfaces import pose_mismatch, relative_pose, rotation_cosine
from locoman.workers.trajopt.constants import FRICTION_EPS
from locoman.workers.trajopt.pieces.base import INF, Piece, Pieces, SequenceBounds


def geometry_rows(pcs: Pieces, k, partner, q, pose, P):
    """Contact geometry (d_z, n_x, n_y = 0; d_x, d_y in patch; n_z < 0) [m, 1]."""
    pa, Ra = pcs.surface(k, q, pose, P)
    pp, Rp = pcs.surface(partner, q, pose, P)
    d, n = Rp.T @ (pa - pp), Rp.T @ Ra[:, 2]
    return ca.vertcat(d[2], n[0], n[1], d[0], d[1], n[2])


def wrench_rows(w, Ra, Rp, mu, patch):
    """Rows ≥ 0 of the contact wrench cone: friction, f_n, CoP x/y, torsion (8 rows)."""
    fp = Rp.T @ w[:3]
    fn = fp[2]
    ft = ca.sqrt(fp[0] ** 2 + fp[1] ** 2 + FRICTION_EPS**2)
    m = Ra.T @ w[3:]
    hx, hy = patch[0], patch[1]
    mut = TORSION * mu * ca.fmin(hx, hy)
    return ca.vertcat(
        mu * fn - ft,
        fn,
        hy * fn - m[0],
        hy * fn + m[0],
        hx * fn - m[1],
        hx * fn + m[1],
        mut * fn - m[2],
        mut * fn + m[2],
    )


def build(pcs: Pieces) -> list[Piece]:
    return [contacts(pcs)]


def sliding_combos(pcs: Pieces) -> tuple[int, ...]:
    """Indices of the combos (interface, partner) the scenario allows to ``slide``."""
    allowed = pcs.scenario.allowed
    return tuple(c for c, (k, p) in enumerate(pcs.combos) if (p, "slide") in allowed[k])


def contacts(pcs: Pieces) -> Piece:
    """Per combo: sticking (relative pose kept i → i+1), geometry at i, wrench cone at i;
    for a combo that may slide also its sliding friction over i → i+1 and f_t at i."""
    S = pcs.symbols()
    xa, xb, u, P = S["xa"], S["xb"], S["u"], pcs.split_gp(S["gp"])
    sliding = sliding_combos(pcs)
    qa, pose_a = pcs.knot(xa, S["ra"])
    qb, pose_b = pcs.knot(xb, S["rb"])
    W = pcs.wrenches(u)
    rows = []
    for c, (k, partner) in enumerate(pcs.combos):
        fa, fp = pcs.surface(k, qa, pose_a, P), pcs.surface(partner, qa, pose_a, P)
        fb = pcs.surface(k, qb, pose_b, P), pcs.surface(partner, qb, pose_b, P)
        ra, rb = relative_pose(*fa, *fp), relative_pose(*fb[0], *fb[1])
        rows.append((f"stick:{c}", ca.vertcat(pose_mismatch(ra, rb), rotation_cosine(ra, rb))))
        rows.append((f"geom:{c}", geometry_rows(pcs, k, partner, qa, pose_a, P)))
        ki = pcs.active.index(k)
        rows.append(
            (
                f"wrench:{c}",
                wrench_rows(W[ki], fa[1], fp[1], P["mu"][c], P["patch"][2 * ki : 2 * ki + 2]),
            )
        )
        if c in sliding:
            v = slip_velocity(offset(fa[0], *fp), offset(fb[0][0], *fb[1]), S["dt"])
            ft, target, _ = sliding_force(W[ki][:3], fp[1], P["mu"][c], v)
            rows.append((f"slide:{c}", ft - target))
            rows.append((f"tangent:{c}", ft))
    vs = ("xa", "xb", "u", "dt") if sliding else ("xa", "xb", "u")
    return pcs.make_piece("contacts", "interval", vs, ("ra", "rb", "gp"), S, rows)


def new_contact(prefix: Prefix, k: int, name: str) -> bool:
    """Whether ``name``'s contact in c_k is new (not a kept sticking contact of c_{k-1})."""
    cur = prefix.modes[k][name]
    if cur.free or k == 0:
        return False
    prev = prefix.modes[k - 1][name]
    return not (prev == cur and cur.type == "stick")


def geometry_bounds(sb: SequenceBounds, piece: str, m: int, c: int) -> None:
    """Geometry block ``geom:c`` of instance m of ``piece``: on the partner's plane with
    normals opposed (= 0), inside the patch (|d_x| ≤ p_x, |d_y| ≤ p_y), n_z ≤ −0.5."""
    name, partner = sb.pcs.combos[c]
    px, py = patch_limits(sb.scenario, name, partner)
    r = sb.rows(piece, m, f"geom:{c}")
    sb.lbg[r[:3]], sb.ubg[r[:3]] = 0.0, 0.0
    sb.lbg[r[3]], sb.ubg[r[3]] = -px, px
    sb.lbg[r[4]], sb.ubg[r[4]] = -py, py
    sb.lbg[r[5]], sb.ubg[r[5]] = -INF, -0.5


def slides_into(prefix: Prefix, k: int, name: str, partner: str) -> bool:
    """Whether ``name`` slides on ``partner`` in c_{k-1} (so it touches it at q_k too)."""
    prev = prefix.modes[k - 1][name] if k > 0 else None
    return prev is not None and prev.partner == partner and prev.type == "slide"


def bounds(sb: SequenceBounds) -> None:
    """Contact (interface, partner) of stage k: sticking over every interval of the stage
    (so a kept contact stays fixed across the transition, eq. 9a), the wrench cone over
    the stage's intervals and the geometry at the stage's first knot if it is new. A
    ``slide`` contact instead has the geometry at every knot of its stage (the last one
    too: the first knot of the next stage, or the terminal piece's at knot N), Coulomb's
    sliding friction over every interval and the wrench cone without its friction row."""
    sc, n, N = sb.scenario, sb.n, sb.N
    for c, (name, partner) in enumerate(sb.pcs.combos):
        # over the last interval a contact between two resting bodies is kept by the
        # integration rows already; its sticking rows would only repeat them (LICQ)
        implied = {sc.interface(name).body, sc.interface(partner).body} <= sb.resting
        for i in range(N):
            k = i // n
            st = sb.prefix.modes[k][name]
            if st.partner != partner:
                continue
            if st.type == "stick" and not (implied and i == N - 1):  # row 6: cos θ ≥ 0.5
                sb.rng("contacts", i, f"stick:{c}", [0.0] * 6 + [0.5], [0.0] * 6 + [INF])
            if st.type == "slide":
                sb.rng("contacts", i, f"wrench:{c}", 0.0, INF, idx=slice(1, None))
                sb.eq("contacts", i, f"slide:{c}")
                geometry_bounds(sb, "contacts", i, c)
                continue
            sb.rng("contacts", i, f"wrench:{c}", 0.0, INF)
            if i == k * n and new_contact(sb.prefix, k, name):
                geometry_bounds(sb, "contacts", i, c)
        for k in range(1, sb.K):  # a slide released or switched at q_k touches it there
            if (
                slides_into(sb.prefix, k, name, partner)
                and sb.prefix.modes[k][name].partner != partner
            ):
                geometry_bounds(sb, "contacts", k * n, c)
