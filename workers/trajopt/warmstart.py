"""Warm start of problem (10) from the kinematic configurations c_0..c_K.

Stage k moves from configuration k to k+1 along the tangent-space geodesic
(``pin.interpolate`` for the robot, ``M_k · exp6(s · log6(M_k⁻¹ M_{k+1}))`` for the
box); the last knot holds c_K's configuration. Velocities, accelerations and twists
are the finite differences that satisfy the semi-implicit Euler rule of eq. (10)
exactly; wrenches are a static load split (feet carry the robot, the box rests on
its support or is held by the hands). Units: [m], [rad], [s], [N].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from locoman.common.geometry import object_surface
from locoman.common.modes import Prefix
from locoman.common.robot.body import GRAVITY
from locoman.common.scenario import Scenario
from locoman.workers.trajopt.placement import shape_placements
from locoman.workers.trajopt.throw import holders, shape_throws

#: Default stage duration guess [s], clipped into the scenario's bounds.
T_GUESS = 1.5
#: Squeeze force [N] of each hand on the box in the warm start.
SQUEEZE = 10.0
#: ``balance`` corrects the moments of the contact wrenches by this factor less than
#: the forces [m]: a correction of 1 N·m costs what 1/0.3 N does, so the residual goes
#: to the forces and the centres of pressure stay nearer the patches (the cones of
#: problem (10)). Measured 2026-12-17 on single solves (throw / lift total IPOPT time):
#: 1 → 64.9 / 27.0 s, 0.3 → 37.9 / 20.7 s, 0.1 → 30.7 / 33.5 s, 0.03 → 40.3 / 45.1 s.
MOMENT_SCALE = 0.3


@dataclass
class WarmStart:
    """Per-knot references and initial values (arrays over knots/intervals)."""

    qref: np.ndarray  # (N+1, nq)
    oref: np.ndarray  # (N+1, 7)
    v: np.ndarray  # (N+1, nv)
    h: np.ndarray  # (N+1, 6)
    twist: np.ndarray  # (N+1, 6)
    a: np.ndarray  # (N, nv)
    acc: np.ndarray  # (N, 6)
    wrenches: np.ndarray  # (N, n_active, 6) [N, N·m], world, on the interface's own body
    durations: np.ndarray  # (K,) [s]


def _se3(pose) -> pin.SE3:
    return pin.XYZQUATToSE3(np.asarray(pose, dtype=float))


def hermite(s: float) -> tuple[float, float, float]:
    """Weights (h01, h10, h11) of the end value and the start and end slopes.

    h01 = 3s² − 2s³; the slope terms s(1−s)⁴ and s⁴(s−1) keep their slope at one
    end only and stay small (|h| ≤ 0.082), so a release velocity is built up late in
    the stage before it and lost early in the stage after it.
    """
    return s * s * (3.0 - 2.0 * s), s * (1.0 - s) ** 4, s**4 * (s - 1.0)


def interpolate_configs(model, configs, knots: int, flying=(), durations=None, vel=None):
    """(qref (N+1, nq), oref (N+1, 7)) along the tangent space between configurations.

    Stages listed in ``flying`` (box untouched) move the box centre on the ballistic
    arc through both end poses (duration ``durations[k]`` [s]); others ease in and out.
    ``vel[k] = (robot v, box v)`` [rad/s, m/s] gives configuration k a velocity (a
    release): the stages on either side of it pass through it with that slope
    (``hermite``).
    """
    vel = vel or {}
    qs, os_ = [], []
    for k in range(len(configs) - 1):
        (q0, o0), (q1, o1) = configs[k], configs[k + 1]
        M0, d = _se3(o0), pin.log6(_se3(o0).inverse() * _se3(o1))
        dq = pin.difference(model, q0, q1)
        T = 1.0 if durations is None else durations[k]
        zero = (np.zeros(model.nv), np.zeros(3))
        (va, ba), (vb, bb) = vel.get(k, zero), vel.get(k + 1, zero)
        for j in range(knots):
            s = j / knots
            h01, h10, h11 = hermite(s)
            qs.append(pin.integrate(model, q0, h01 * dq + T * (h10 * va + h11 * vb)))
            pose = pin.SE3ToXYZQUAT(M0 * pin.exp6(d * h01))
            pose[:3] += T * (h10 * ba + h11 * bb)
            if k in flying:
                tau = j / knots
                v0 = (np.asarray(o1[:3]) - o0[:3]) / T - 0.5 * GRAVITY * T
                pose[:3] = o0[:3] + v0 * tau * T + 0.5 * GRAVITY * (tau * T) ** 2
            os_.append(pose)
    qs.append(np.asarray(configs[-1][0], dtype=float))
    os_.append(np.asarray(configs[-1][1], dtype=float))
    qref = np.array(qs)
    lo, hi = model.lowerPositionLimit[7:], model.upperPositionLimit[7:]
    qref[:, 7:] = np.clip(qref[:, 7:], lo, hi)
    return qref, np.array(os_)


def carry(scenario: Scenario, prefix: Prefix, model, qref, oref, knots: int, skip=()) -> None:
    """In a stage where hands hold the box off any support, the box rides with the
    first holding hand (its grasp pose from the stage's first knot), so the warm start
    keeps that sticking contact exactly (``oref`` is changed in place). Stages in
    ``skip`` are laid out elsewhere (a tracked carry to a release)."""
    data = model.createData()
    for k, mode in enumerate(prefix.modes[:-1]):
        if k in skip:
            continue
        hands, _, support = holders(scenario, mode)
        if support or not hands:
            continue  # on a support the box stays where problem (8) put it
        fid = model.getFrameId(scenario.interface(hands[0]).frame)
        j0 = k * knots
        pin.framesForwardKinematics(model, data, qref[j0])
        grasp = data.oMf[fid].inverse() * _se3(oref[j0])
        for j in range(j0 + 1, j0 + knots + 1):
            pin.framesForwardKinematics(model, data, qref[j])
            oref[j] = pin.SE3ToXYZQUAT(data.oMf[fid] * grasp)


def warm_start(
    scenario: Scenario, prefix: Prefix, configs, robot, knots: int, durations=None
) -> WarmStart:
    """Interpolate ``configs`` [(q, object pose)] for c_0..c_K into a full initial guess."""
    model = robot.model
    data = model.createData()
    K = prefix.depth
    lo, hi = scenario.trajopt.stage_duration
    T = np.clip(np.full(K, T_GUESS) if durations is None else np.asarray(durations, float), lo, hi)
    flying = [
        k
        for k in range(K)
        if not any(
            not st.free
            and (
                scenario.interface(st.interface).body == "object"
                or scenario.interface(st.partner).body == "object"
            )
            for st in prefix.modes[k].states
        )
    ]
    configs, T, vel, paths = shape_throws(
        scenario, prefix, configs, model, T, flying, free_T=durations is None, knots=knots
    )
    qref, oref = interpolate_configs(model, configs, knots, flying, T, vel)
    paths.update(shape_placements(scenario, prefix, model, qref, oref, knots, skip=paths))
    carry(scenario, prefix, model, qref, oref, knots, skip=paths)
    for k, (qs, poses) in paths.items():  # a carry to a release or onto the table, by IK
        qref[k * knots : (k + 1) * knots + 1], oref[k * knots : (k + 1) * knots + 1] = qs, poses
    N = K * knots
    dt = np.repeat(T / knots, knots)
    v = np.zeros((N + 1, model.nv))
    tw = np.zeros((N + 1, 6))
    for i in range(N):
        v[i + 1] = pin.difference(model, qref[i], qref[i + 1]) / dt[i]
        tw[i + 1] = pin.log6(_se3(oref[i]).inverse() * _se3(oref[i + 1])).vector / dt[i]
    # v_N is the last difference (the integration rule holds at the last interval too)
    a = np.diff(v, axis=0) / dt[:, None]
    acc = np.diff(tw, axis=0) / dt[:, None]
    h = np.array(
        [pin.computeCentroidalMomentum(model, data, qref[i], v[i]).vector for i in range(N + 1)]
    )
    W = np.zeros((N, len(scenario.active), 6))
    m_box, M = scenario.box.mass, robot.mass
    for i in range(N):
        mode = prefix.modes[i // knots]
        held, feet, support = holders(scenario, mode)
        carried = 0.0 if support or not held else m_box
        pin.framesForwardKinematics(model, data, qref[i])
        for c, name in enumerate(scenario.active):
            iface = scenario.interface(name)
            if name in feet:
                W[i, c, 2] = (M + carried) * -GRAVITY[2] / len(feet)
            elif name in held:
                z = data.oMf[model.getFrameId(iface.frame)].rotation[:, 2]
                W[i, c, :3] = -SQUEEZE * z + carried * GRAVITY / len(held)
            elif iface.body == "object" and not mode[name].free:  # the box's support
                W[i, c, 2] = m_box * -GRAVITY[2]
    for i in range(N):
        W[i] = balance(
            scenario,
            robot,
            data,
            prefix.modes[i // knots],
            qref[i],
            v[i],
            a[i],
            oref[i],
            tw[i],
            acc[i],
            W[i],
        )
    return WarmStart(qref, oref, v, h, tw, a, acc, W, T)


def balance(scenario, robot, data, mode, q, v, a, pose, twist, acc, W):
    """Closest wrenches to ``W`` [N, N·m] that satisfy the RNEA base rows and the box's
    Newton–Euler equations at one knot (minimum-norm correction, least squares, its
    moments weighted by ``MOMENT_SCALE``)."""
    model = robot.model
    on = [k for k, n in enumerate(scenario.active) if not mode[n].free]
    if not on:
        return W
    pin.computeJointJacobians(model, data, q)
    pin.framesForwardKinematics(model, data, q)
    A = np.zeros((12, 6 * len(on)))
    R = pin.Quaternion(*np.asarray(pose)[[6, 3, 4, 5]]).toRotationMatrix()
    box = scenario.box
    Ib = np.diag(box.inertia)
    for col, k in enumerate(on):
        name = scenario.active[k]
        iface, st = scenario.interface(name), mode[name]
        blk = slice(6 * col, 6 * col + 6)
        if iface.body == "robot":
            fid = model.getFrameId(iface.frame)
            J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            A[:6, blk] = J[:, :6].T
        if iface.body == "object" or scenario.interface(st.partner).body == "object":
            sgn = 1.0 if iface.body == "object" else -1.0
            p = contact_point(scenario, robot, data, name, q, pose)
            r = p - pose[:3]
            skew = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
            A[6:9, blk][:, :3] = sgn * R.T
            A[9:12, blk][:, :3] = sgn * R.T @ skew
            A[9:12, blk][:, 3:] = sgn * R.T
    tau = pin.rnea(model, data, q, v, a)[:6]
    vb, wb = twist[:3], twist[3:]
    b = np.concatenate(
        [
            tau,
            box.mass * (acc[:3] + np.cross(wb, vb)) - R.T @ (box.mass * GRAVITY),
            Ib @ acc[3:] + np.cross(wb, Ib @ wb),
        ]
    )
    w0 = np.concatenate([W[k] for k in on])
    # weighted minimum norm: δ = S·argmin ‖z‖ s.t. A S z = r, S = diag(1, MOMENT_SCALE)
    scale = np.tile(np.r_[np.ones(3), np.full(3, MOMENT_SCALE)], len(on))
    delta = scale * np.linalg.lstsq(A * scale, b - A @ w0, rcond=None)[0]
    out = W.copy()
    for col, k in enumerate(on):
        out[k] = w0[6 * col : 6 * col + 6] + delta[6 * col : 6 * col + 6]
    return out


def contact_point(scenario: Scenario, robot, data, name: str, q, pose) -> np.ndarray:
    """World contact point [m] of an active interface (its frame origin)."""
    iface = scenario.interface(name)
    if iface.body == "robot":
        return np.array(data.oMf[robot.model.getFrameId(iface.frame)].translation)
    return object_surface(scenario, iface, pose)[0]
