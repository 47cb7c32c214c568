"""The integrated momentum balance of problem (10), shared by the NLP and the validator.

The wrenches are constant over an interval [t_i, t_{i+1}] (dt_i [s]), so the momentum
a body has at the interval's ends differs by their impulse, exactly:

* robot (centroidal momentum h = A_G(q) v about the CoM, [kg m/s, kg m²/s]):
  e_i = (h_{i+1} − h_i)/dt_i − (Σf + Mg; Σ(p − c_i) × f + τ) = 0;
* box (world frame, about its centre): (m(R v)_{i+1} − m(R v)_i)/dt_i − (Σf + mg) = 0 and
  ((R I ω)_{i+1} − (R I ω)_i)/dt_i − Σ(τ + (p − x_i) × f) = 0, with (v, ω) its body twist.

Problem (10) imposes these rows as equalities; the validator judges them against
``common.end_state.drift_bounds``. Every function takes CasADi or NumPy arguments alike.
Units: [N], [N·m].
"""

from __future__ import annotations


def integrated_residual(h_a, h_b, dt, wrench):
    """e_i = (h_b − h_a)/dt − wrench: the momentum change per second that the interval's
    wrench does not deliver [N, N·m]."""
    return (h_b - h_a) / dt - wrench


def box_integrated_residual(mass, inertia, pose_a, pose_b, dt, force, moment):
    """(linear [N], angular [N·m]) integrated residual of the box over an interval.

    ``pose_a`` and ``pose_b`` are (R, twist) at the two knots: R the body's rotation
    (3×3), twist its body-frame (v, ω); ``inertia`` the body-frame inertia matrix;
    ``force`` and ``moment`` the total wrench (gravity included) about the centre at t_i.
    """
    (Ra, ta), (Rb, tb) = pose_a, pose_b
    linear = mass * (Rb @ tb[:3] - Ra @ ta[:3]) / dt - force
    angular = (Rb @ (inertia @ tb[3:]) - Ra @ (inertia @ ta[3:])) / dt - moment
    return linear, angular
