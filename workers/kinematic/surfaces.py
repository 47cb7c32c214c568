"""Interface surfaces as frames, and the contact and relative-pose residuals of (8)-(9).

Every interface is a frame (p [m], R) whose z axis is the outward normal of its
surface, plus patch half extents [m] along the frame's x and y (``inf`` for the
floor). Robot interfaces use the operational frames of ``common.robot``; box faces
and the tabletop use the face frames of ``common.geometry``. The functions work on
CasADi SX and DM alike.
"""

from __future__ import annotations

import casadi as ca


def contact_residuals(pa, Ra, pp, Rp):
    """Contact of frame A on surface P: (eq [3], tangential offset [2], normal·normal [1]).

    ``eq = (d_z, n_x, n_y)`` must vanish: A's origin on P's plane and A's normal
    opposed to P's. ``offset = (d_x, d_y)`` is bounded by P's patch (minus margins)
    and ``n_z`` must be negative (opposed, not aligned). d = Rpᵀ(pa − pp), n = Rpᵀ za.
    """
    d = Rp.T @ (pa - pp)
    n = Rp.T @ Ra[:, 2]
    return ca.vertcat(d[2], n[0], n[1]), ca.vertcat(d[0], d[1]), n[2]


def relative_pose(pa, Ra, pp, Rp):
    """Pose of frame A in frame P: position [m] (3) and rotation (3×3)."""
    return Rp.T @ (pa - pp), Rp.T @ Ra


def rotation_cosine(rel_a, rel_b):
    """cos θ = (tr(R_aᵀR_b) − 1)/2 of the rotation between two relative poses [1].

    ``pose_mismatch``'s sin-type rows also vanish at θ = π; a row cos θ ≥ 0 rules
    the flip out."""
    E = rel_a[1].T @ rel_b[1]
    return 0.5 * (E[0, 0] + E[1, 1] + E[2, 2] - 1.0)


def pose_mismatch(rel_a, rel_b):
    """(9a)/(9b) residual [6] between two relative poses: Δposition [m] and
    vee(R_aᵀR_b − R_bᵀR_a)/2 (= sin of the rotation error) [rad]."""
    (pa, Ra), (pb, Rb) = rel_a, rel_b
    E = Ra.T @ Rb
    return ca.vertcat(
        pb - pa, 0.5 * ca.vertcat(E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1])
    )
