"""Contact pieces of problem (10): sticking, contact geometry and the contact wrench cone.

Every contact — a sole on the floor, the box bottom on a support, a palm on a box
face — obeys the contact wrench cone of its own patch (half extents h_x, h_y in its
frame): friction cone about the partner's normal, f_n ≥ 0, centre of pressure inside
the patch (|m_x| ≤ h_y f_n, |m_y| ≤ h_x f_n) and torsion |m_z| ≤ ``TORSION``·μ·min(h)·f_n
(``common.contact_rules``). A palm pushes and rubs; it is not glued to the box.
Units: [m], [N], [N·m].
"""

from __future__ import annotations

import casadi as ca

from common.contact_rules import TORSION
from workers.kinematic.surfaces import pose_mismatch, relative_pose, rotation_cosine
from workers.trajopt.constants import FRICTION_EPS


def geometry_rows(pcs, k, partner, q, pose, P):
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


def contacts_piece(pcs):
    """Per combo: sticking (relative pose kept i → i+1), geometry at i, wrench cone at i."""
    S = pcs.symbols()
    xa, xb, u, P = S["xa"], S["xb"], S["u"], pcs.split_gp(S["gp"])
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
    return pcs.make_piece("contacts", "interval", ("xa", "xb", "u"), ("ra", "rb", "gp"), S, rows)
