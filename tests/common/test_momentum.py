"""The integrated momentum rule (common/momentum.py) on hand-made motions with known wrenches."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from locoman.common.inverse_dynamics import balance_base, mass_matrix
from locoman.common.momentum import box_integrated_residual, integrated_residual
from locoman.common.robot import load_robot

GRAVITY = np.array([0.0, 0.0, -9.81])


def _flight(dt: float, span: float = 0.2):
    """A G1 in free flight swinging its arms at 6 rad/s peak, built by the rule: the
    joints follow a sine, and each interval's base velocity is solved for so that
    A_G(q_{i+1}) v_{i+1} = h_i + dt (M g; 0) (gravity the only wrench)."""
    robot = load_robot()
    model, data = robot.model, robot.model.createData()
    weight = np.concatenate([robot.mass * GRAVITY, np.zeros(3)])
    arms = [model.joints[model.getJointId(n)].idx_v for n in robot.joint_names if "shoulder" in n]
    n = round(span / dt)
    q, v = robot.q_standing.copy(), np.zeros(model.nv)
    qs, vs, hs = [q], [v], [pin.computeCentroidalMomentum(model, data, q, v).np.copy()]
    for i in range(n):
        v_next = np.zeros(model.nv)
        v_next[arms] = 6.0 * np.sin(np.pi * (i + 1) * dt / span)
        target = hs[-1] + dt * weight
        for _ in range(30):  # Newton on the base velocity (A_G's base block is invertible)
            q_next = pin.integrate(model, q, dt * v_next)
            A = pin.computeCentroidalMap(model, data, q_next)
            v_next[:6] += np.linalg.solve(A[:, :6], target - A @ v_next)
        q, v = pin.integrate(model, q, dt * v_next), v_next
        qs.append(q)
        vs.append(v)
        hs.append(pin.computeCentroidalMomentum(model, data, q, v).np.copy())
    return model, data, weight, np.array(qs), np.array(vs), np.array(hs)


def _readings(dt: float):
    """(largest integrated residual, largest knot-wise reading) of the flight [N, N·m]."""
    model, data, weight, qs, vs, hs = _flight(dt)
    integrated, knot = 0.0, 0.0
    for i in range(len(qs) - 1):
        e = integrated_residual(hs[i], hs[i + 1], dt, weight)
        integrated = max(integrated, float(np.max(np.abs(e))))
        a = (vs[i + 1] - vs[i]) / dt
        dh = pin.computeCentroidalMomentumTimeVariation(model, data, qs[i], vs[i], a)
        rate = np.concatenate([dh.linear, dh.angular])
        knot = max(knot, float(np.max(np.abs(rate - weight))))
    return integrated, knot


def test_a_fast_flight_built_by_the_rule_integrates_exactly():
    """A free-flying G1 swinging its arms fast, integrated by the rule, has no integrated
    residual (below 1e-6 of M·g) while its knot-wise reading shows the truncation."""
    integrated, knot = _readings(0.02)
    weight = load_robot().mass * 9.81
    assert integrated < 1e-6 * weight
    assert knot > 1e-3 * weight  # the scheme's truncation is real on this motion


def test_the_knot_wise_reading_is_first_order_in_dt():
    """Halving dt halves the knot-wise reading (O(dt·|v|·|a|)), the truncation the
    validator reports and does not judge."""
    _, coarse = _readings(0.02)
    _, fine = _readings(0.01)
    assert 1.6 < coarse / fine < 2.5


def test_a_ballistic_spinning_box_conserves_its_world_momentum():
    """A torque-free box spinning about a principal axis with constant body twist keeps
    R I ω: the angular residual is zero; the linear one is zero for the gravity impulse."""
    m, inertia = 1.0, np.diag([0.01, 0.02, 0.03])
    dt, w = 0.05, np.array([0.0, 0.0, 4.0])
    Ra = pin.exp3(np.array([0.0, 0.0, 0.3]))
    Rb = Ra @ pin.exp3(dt * w)
    v_world_a = np.array([1.0, 0.0, 2.0])
    v_world_b = v_world_a + dt * GRAVITY
    ta = np.concatenate([Ra.T @ v_world_a, w])
    tb = np.concatenate([Rb.T @ v_world_b, w])
    lin, ang = box_integrated_residual(m, inertia, (Ra, ta), (Rb, tb), dt, m * GRAVITY, 0 * w)
    assert np.max(np.abs(lin)) < 1e-12 and np.max(np.abs(ang)) < 1e-12


@pytest.mark.parametrize("seed", [0, 1])
def test_balance_base_zeroes_the_base_rows_by_the_base_acceleration(seed):
    """balance_base returns rnea(q, v, a + (δ, 0)) − Jᵀw for some δ: its base rows vanish
    and its joint rows equal pinocchio's rnea at the shifted acceleration."""
    robot = load_robot()
    model, data = robot.model, robot.model.createData()
    rng = np.random.default_rng(seed)
    q = pin.integrate(model, robot.q_standing, 0.3 * rng.standard_normal(model.nv))
    v, a, ext = (rng.standard_normal(model.nv) for _ in range(3))
    tau = pin.rnea(model, data, q, v, a) - ext
    out, delta = balance_base(mass_matrix(model, data, q), tau)
    shifted = a.copy()
    shifted[:6] += delta
    expected = pin.rnea(model, data, q, v, shifted) - ext
    assert np.max(np.abs(expected[:6])) < 1e-8
    assert np.allclose(out, expected, atol=1e-8)
