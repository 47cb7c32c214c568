"""Quaternion and SE(3) maps in CasADi (SX or MX), matching pinocchio's conventions.

Quaternions are stored ``x y z w`` (pinocchio / Eigen coefficient order). Twists are
``(v, ω)``: linear part first [m/s or m], angular part second [rad/s or rad].

Every map with a ``sin(θ)/θ``-type singularity at θ = 0 switches to a Taylor
expansion below ``_SMALL`` (in θ²) and evaluates the exact branch on a *guarded*
argument, so that neither branch produces NaN in first or second derivatives
(``casadi.if_else`` evaluates both branches: an unguarded ``sqrt(0)`` would poison
the exact Hessian with ``0 · inf``).
"""

from __future__ import annotations

import casadi as ca

_SMALL = 1e-4  # threshold on θ² [rad²] below which Taylor branches are used


def skew(w):
    """Cross-product matrix ``[w]×`` of a 3-vector, so that ``[w]× x = w × x``."""
    return ca.vertcat(
        ca.horzcat(0, -w[2], w[1]),
        ca.horzcat(w[2], 0, -w[0]),
        ca.horzcat(-w[1], w[0], 0),
    )


def quat_to_rot(q):
    """Rotation matrix of quaternion ``q = (x, y, z, w)``, Eigen's formula verbatim.

    No normalisation: for a non-unit quaternion the result is ``|q|²``-scaled off
    SO(3) exactly as ``pinocchio`` / ``Eigen::Quaternion::toRotationMatrix`` would.
    """
    x, y, z, w = q[0], q[1], q[2], q[3]
    tx, ty, tz = 2 * x, 2 * y, 2 * z
    twx, twy, twz = tx * w, ty * w, tz * w
    txx, txy, txz = tx * x, ty * x, tz * x
    tyy, tyz, tzz = ty * y, tz * y, tz * z
    return ca.vertcat(
        ca.horzcat(1 - (tyy + tzz), txy - twz, txz + twy),
        ca.horzcat(txy + twz, 1 - (txx + tzz), tyz - twx),
        ca.horzcat(txz - twy, tyz + twx, 1 - (txx + tyy)),
    )


def quat_mul(a, b):
    """Hamilton product ``a ⊗ b`` of two ``x y z w`` quaternions."""
    av, aw = a[0:3], a[3]
    bv, bw = b[0:3], b[3]
    vec = aw * bv + bw * av + ca.cross(av, bv)
    return ca.vertcat(vec, aw * bw - ca.dot(av, bv))


def quat_conj(q):
    """Conjugate ``(-x, -y, -z, w)``."""
    return ca.vertcat(-q[0:3], q[3])


def _guarded_theta(t2):
    """θ = sqrt(θ²) evaluated on max(θ², _SMALL) so its derivatives stay finite."""
    return ca.sqrt(ca.if_else(t2 < _SMALL, _SMALL, t2))


def exp3_quat(w):
    """Unit quaternion ``exp(ω)`` of a rotation vector ``ω`` [rad] (x y z w)."""
    t2 = ca.dot(w, w)
    th = _guarded_theta(t2)
    s_exact = ca.sin(th / 2) / th
    c_exact = ca.cos(th / 2)
    s_taylor = 0.5 - t2 / 48 + t2**2 / 3840
    c_taylor = 1 - t2 / 8 + t2**2 / 384
    small = t2 < _SMALL
    s = ca.if_else(small, s_taylor, s_exact)
    c = ca.if_else(small, c_taylor, c_exact)
    return ca.vertcat(s * w, c)


def log3_quat(q):
    """Rotation vector ``ω`` [rad], |ω| ≤ π, of a unit quaternion (x y z w).

    The quaternion is first brought to the hemisphere ``w ≥ 0`` (``q`` and ``−q`` are
    the same rotation), as pinocchio's ``quaternion::log3`` does.
    """
    sgn = ca.if_else(q[3] >= 0, 1, -1)
    vec = sgn * q[0:3]
    w = sgn * q[3]
    n2 = ca.dot(vec, vec)
    n = _guarded_theta(n2)
    exact = 2 * ca.atan2(n, w) / n
    # atan(x)/x = 1 - x²/3 + x⁴/5 - x⁶/7 with x = n/w (w ≈ 1 on this branch)
    x2 = n2 / (w * w)
    taylor = 2 / w * (1 - x2 / 3 + x2**2 / 5 - x2**3 / 7)
    return ca.if_else(n2 < _SMALL, taylor, exact) * vec


def se3_left_jacobian(w):
    """Matrix ``V(ω) = I + A [ω]× + B [ω]×²`` with A = (1−cos θ)/θ², B = (θ−sin θ)/θ³.

    ``exp6((v, ω))`` has translation ``V(ω) v``.
    """
    t2 = ca.dot(w, w)
    th = _guarded_theta(t2)
    small = t2 < _SMALL
    a = ca.if_else(small, 0.5 - t2 / 24 + t2**2 / 720, (1 - ca.cos(th)) / (th * th))
    b = ca.if_else(small, 1.0 / 6 - t2 / 120 + t2**2 / 5040, (th - ca.sin(th)) / (th**3))
    W = skew(w)
    return ca.DM.eye(3) + a * W + b * (W @ W)


def se3_left_jacobian_inv(w):
    """``V(ω)⁻¹ = I − ½[ω]× + β [ω]×²``, β = (1 − θ sin θ / (2(1 − cos θ)))/θ²."""
    t2 = ca.dot(w, w)
    th = _guarded_theta(t2)
    exact = (1 - th * ca.sin(th) / (2 * (1 - ca.cos(th)))) / (th * th)
    taylor = 1.0 / 12 + t2 / 720 + t2**2 / 30240 + t2**3 / 1209600
    beta = ca.if_else(t2 < _SMALL, taylor, exact)
    W = skew(w)
    return ca.DM.eye(3) - 0.5 * W + beta * (W @ W)


def pose_integrate(p, quat, nu):
    """Pose ``(p, quat) ⊕ ν``: right-multiplication by ``exp6(ν)``, ν in the body frame.

    Args:
        p: position [m] (3), world frame.
        quat: orientation quaternion (x y z w), body → world.
        nu: body-frame displacement ``(v, ω)`` ([m], [rad]), e.g. twist × dt.

    Returns:
        ``(p', quat')`` with ``p' = p + R(quat) V(ω) v`` and ``quat' = quat ⊗ exp(ω)``
        (unit in → unit out; nothing is renormalised).
    """
    v, w = nu[0:3], nu[3:6]
    p_new = p + quat_to_rot(quat) @ (se3_left_jacobian(w) @ v)
    return p_new, quat_mul(quat, exp3_quat(w))


def pose_difference(p0, quat0, p1, quat1):
    """Body-frame ``ν = log6(M0⁻¹ M1)`` ([m], [rad]) between two poses (x y z w quats)."""
    dq = quat_mul(quat_conj(quat0), quat1)
    w = log3_quat(dq)
    t = quat_to_rot(quat0).T @ (p1 - p0)
    return ca.vertcat(se3_left_jacobian_inv(w) @ t, w)
