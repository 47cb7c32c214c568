"""Dynamics pieces of problem (10): integration, momentum balances, RNEA, h = A_G v.

``dynamics`` (every interval): semi-implicit Euler of robot and box, the robot's
integrated centroidal balance h_{i+1} = h_i + dt_i (Σf + Mg; Σ(p − c) × f + τ), the
box's integrated momentum balance in the world frame, and the box's body-frame
Newton–Euler rows (used by the hold only). ``rnea`` (every interval): the full
dynamics τ = RNEA(q_i, v_i, ã_i) − Σ J_kᵀ w_k with zero base rows and joints within
the URDF effort limits, where ã_i = (ab_i, a_i,joints) carries the dynamics' own base
acceleration ``ab``: the torques are those that, with these wrenches, give the planned
joint accelerations at knot i. ``momentum`` (every knot): h_i = A_G(q_i) v_i.

Every row is an equality except the torques. The momentum the wrenches deliver over an
interval is the momentum the motion has at its ends (docs/trajopt.md, "Integrated
momentum"); the base acceleration of the integration, (v_{i+1} − v_i)/dt_i, and ``ab``
differ by the scheme's truncation O(dt·|v|·|a|), which lands in the base acceleration
the torques are computed for, not in a force on the robot.
Units: [m], [rad], [s], [N], [N·m].
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from locoman.common.momentum import box_integrated_residual, integrated_residual
from locoman.common.robot import lie
from locoman.common.robot.body import GRAVITY
from locoman.workers.trajopt.pieces.base import Piece, Pieces, SequenceBounds


def rot_residual(quat_pred, quat):
    """2·vec(quat_predᶜ ⊗ quat) [rad]: zero iff the two rotations agree (near identity)."""
    return 2 * lie.quat_mul(lie.quat_conj(quat_pred), quat)[0:3]


def build(pcs: Pieces) -> list[Piece]:
    return [dynamics(pcs), rnea(pcs), momentum(pcs)]


def dynamics(pcs: Pieces) -> Piece:
    """Semi-implicit Euler (robot, object), integrated balances, box Newton–Euler."""
    S, sym = pcs.symbols(), pcs.sym
    xa, xb, u, dt, P = S["xa"], S["xb"], S["u"], S["dt"], pcs.split_gp(S["gp"])
    qa, pose_a = pcs.knot(xa, S["ra"])
    qb, pose_b = pcs.knot(xb, S["rb"])
    vb, tb, ta = xb[pcs.xs("v")], xb[pcs.xs("twist")], xa[pcs.xs("twist")]
    qpred = sym.integrate()(qa, dt * vb)
    p_pred, quat_pred = lie.pose_integrate(pose_a[:3], pose_a[3:7], dt * tb)
    W = pcs.wrenches(u)
    F, T, obj = external_wrench(pcs, qa, pose_a, W, P)
    rows = [
        (
            "int_q",
            ca.vertcat(qb[0:3] - qpred[0:3], rot_residual(qpred[3:7], qb[3:7]), qb[7:] - qpred[7:]),
        ),
        ("int_v", vb - xa[pcs.xs("v")] - dt * u[pcs.us("a")]),
        ("int_obj", ca.vertcat(pose_b[:3] - p_pred, rot_residual(quat_pred, pose_b[3:7]))),
        ("int_twist", tb - ta - dt * u[pcs.us("acc")]),
        ("centroidal", integrated_residual(xa[pcs.xs("h")], xb[pcs.xs("h")], dt, ca.vertcat(F, T))),
        ("newton_euler", _newton_euler(pose_a, ta, u[pcs.us("acc")], obj, P)),
        ("box_balance", _box_balance(pose_a, pose_b, ta, tb, dt, obj, P)),
    ]
    return pcs.make_piece(
        "dynamics", "interval", ("xa", "xb", "u", "dt"), ("ra", "rb", "gp"), S, rows
    )


def external_wrench(pcs: Pieces, qa, pose_a, W, P):
    """Robot's total external wrench (Σf + Mg; Σ(p − c) × f + τ about the CoM) at a knot,
    and the wrenches on the box [(wrench, point)]."""
    sc, com = pcs.scenario, pcs.sym.com()(qa)
    F, T = ca.DM(pcs.robot.mass * GRAVITY), ca.DM.zeros(3)
    obj = []
    for k, name in enumerate(pcs.active):
        pk, _ = pcs.surface(name, qa, pose_a, P)
        if sc.interface(name).body == "robot":
            F, T = F + W[k][:3], T + W[k][3:] + ca.cross(pk - com, W[k][:3])
            if pcs.on_object(name):
                obj.append((-W[k], pk))  # reaction of a hand on the box
        else:
            obj.append((W[k], pk))
    return F, T, obj


def _newton_euler(pose, twist, acc, wrenches, P):
    """Body-frame Newton–Euler residual of the box [N, N·m] (eq. 10 object dynamics)."""
    m, I = P["box_mass"], ca.diag(P["box_inertia"])  # noqa: E741
    R = lie.quat_to_rot(pose[3:7])
    v, w = twist[:3], twist[3:]
    F, T = _box_wrench(pose, wrenches, P)
    return ca.vertcat(
        m * (acc[:3] + ca.cross(w, v)) - R.T @ F, I @ acc[3:] + ca.cross(w, I @ w) - R.T @ T
    )


def _box_wrench(pose, wrenches, P):
    """Total wrench on the box (Σf + mg [N]; Σ τ + (p − x) × f about its centre [N·m])."""
    F, T = P["box_mass"] * ca.DM(GRAVITY), ca.DM.zeros(3)
    for wr, pt in wrenches:
        F, T = F + wr[:3], T + wr[3:] + ca.cross(pt - pose[:3], wr[:3])
    return F, T


def _box_balance(pose_a, pose_b, ta, tb, dt, wrenches, P):
    """Integrated momentum balance of the box over an interval, world frame [N, N·m]
    (``common.momentum.box_integrated_residual``)."""
    Ra, Rb = lie.quat_to_rot(pose_a[3:7]), lie.quat_to_rot(pose_b[3:7])
    F, T = _box_wrench(pose_a, wrenches, P)
    lin, ang = box_integrated_residual(
        P["box_mass"], ca.diag(P["box_inertia"]), (Ra, ta), (Rb, tb), dt, F, T
    )
    return ca.vertcat(lin, ang)


def rnea(pcs: Pieces) -> Piece:
    """Full dynamics at knot i: τ = RNEA(q, v, ã) − Σ J_kᵀ w_k, ã = (ab, a_joints) [m/s²,
    rad/s²]; base rows 0, joints ≤ effort."""
    S, sym = pcs.symbols(), pcs.sym
    xa, u = S["xa"], S["u"]
    qa, _ = pcs.knot(xa, S["ra"])
    W = pcs.wrenches(u)
    gen = ca.DM.zeros(pcs.nv)
    for k, name in enumerate(pcs.active):
        iface = pcs.scenario.interface(name)
        if iface.body == "robot":
            nu = sym.frame_velocity(iface.frame)(sym.q, sym.v)
            w = ca.SX.sym("w", 6)
            jtw = ca.Function("jtw", [sym.q, w], [ca.gradient(ca.dot(w, nu), sym.v)])
            gen = gen + jtw(qa, W[k])
    a_dyn = ca.vertcat(u[pcs.us("ab")], u[pcs.us("a")][6:])
    tau = sym.rnea()(qa, xa[pcs.xs("v")], a_dyn) - gen
    return pcs.make_piece(
        "rnea",
        "interval",
        ("xa", "u"),
        ("ra",),
        S,
        [("rnea_base", tau[:6]), ("torque", tau[6:])],
    )


def momentum(pcs: Pieces) -> Piece:
    """h_i = A_G(q_i) v_i at every knot [kg m/s, kg m²/s]."""
    S = pcs.symbols()
    q, _ = pcs.knot(S["x"], S["r"])
    h = pcs.sym.centroidal_momentum()(q, S["x"][pcs.xs("v")])
    return pcs.make_piece(
        "momentum", "knot", ("x",), ("r",), S, [("momentum", S["x"][pcs.xs("h")] - h)]
    )


def effort(sb: SequenceBounds) -> np.ndarray:
    """The joints' URDF effort limits [N·m] (the torque rows' range)."""
    return sb.model.effortLimit[6:]


def bounds(sb: SequenceBounds) -> None:
    """Every interval: integration and the integrated balances (robot and box) = 0,
    RNEA base rows = 0, torques within effort; knots i ≥ 1: h_i = A_G(q_i) v_i (h_0 is
    fixed with x_0). The box's knot-wise Newton–Euler rows stay off: its integrated
    balance is its dynamics (they bind in the hold, at rest)."""
    tau = effort(sb)
    for i in range(sb.N):
        for block in ("int_q", "int_v", "int_obj", "int_twist", "centroidal", "box_balance"):
            sb.eq("dynamics", i, block)
        sb.eq("rnea", i, "rnea_base")
        sb.rng("rnea", i, "torque", -tau, tau)
    for j in range(1, sb.N + 1):
        sb.eq("momentum", j, "momentum")
