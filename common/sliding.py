"""Coulomb sliding friction of a ``slide`` contact, shared by problem (10) and the validator.

A ``slide`` contact keeps its surface and normal but not its tangential position; the
friction it carries is Coulomb's *sliding* friction, never static friction:

    f_t = −μ f_n v_t / √(‖v_t‖² + ε²),   ε = ``SLIP_EPS``,

with f = the force on the active body (world axes), f_n = z_P · f, f_t its tangential
part in the partner's frame P (x, y of P), μ the partner's friction and v_t the
tangential *slip velocity*: the velocity of the active interface's frame origin relative
to the partner, in P's axes. Over interval i it is taken from the knots' positions,

    v_t = (d_{i+1} − d_i)_{x,y} / dt_i,   d_j = R_P(j)ᵀ (p_A(j) − p_P(j)),

which under the semi-implicit Euler rule of problem (10) (q_{i+1} = q_i ⊕ dt_i v_{i+1})
is the slip over the interval: the friction of interval i opposes the displacement it
makes (implicit in the velocity: a slip that slows down is damped, it never reverses
within an interval). The smoothing ε = 0.01 m/s: at 0.1 m/s the friction is 99.5 %
of μ f_n and at 1 cm/s 71 %, so a push at the speeds of a few cm/s upwards is Coulomb's
law, while the residual stays smooth (its curvature in v_t is ~μ f_n / ε) and no
direction is picked at v_t = 0. **At ‖v_t‖ → 0 the friction vanishes**: a ``slide``
contact that does not slip carries (nearly) no tangential force, like an ice-smooth
contact, so a box that must be held by friction at rest needs ``stick``. The same rule
holds at a contact's rest (the hold of c_K: v_t = 0, f_t = 0). For the same reason a
slide alone never brings a box exactly to rest (the friction fades with the slip, to
μ f_n ‖v_t‖/ε below ε): a box that stops sliding does so in a ``stick`` stage (slide →
stick on the same partner), whose static cone takes the rest of its momentum.

Every function works on numpy arrays and CasADi SX alike (only ``@``, ``.T``, slicing
and powers). Units: [m], [s], [m/s], [N].
"""

from __future__ import annotations

#: Smoothing ε [m/s] of the slip direction v_t / √(‖v_t‖² + ε²) (module docstring).
SLIP_EPS = 0.01


def offset(pa, pp, Rp):
    """Position [m] of the active frame origin ``pa`` in the partner's frame (pp, Rp):
    x, y tangential, z along the partner's normal."""
    return Rp.T @ (pa - pp)


def slip_velocity(d_a, d_b, dt):
    """Tangential slip velocity [m/s] over an interval of ``dt`` [s] from the offsets
    ``d_a``, ``d_b`` (``offset``) at its two knots: (d_b − d_a)_{x,y} / dt."""
    return (d_b[0:2] - d_a[0:2]) / dt


def sliding_force(f, Rp, mu, v):
    """(f_t [2] in the partner's axes, f_t* [2] = −μ f_n v / √(‖v‖² + ε²), f_n [N]) of the
    force ``f`` [N] (world) on the active body, partner rotation ``Rp``, slip ``v`` [m/s]."""
    fp = Rp.T @ f
    fn = fp[2]
    target = -mu * fn / (v[0] ** 2 + v[1] ** 2 + SLIP_EPS**2) ** 0.5 * v
    return fp[0:2], target, fn


def sliding_residual(f, Rp, mu, v):
    """f_t − f_t* [N] (2): zero iff ``f`` is Coulomb's sliding friction for slip ``v``."""
    ft, target, _ = sliding_force(f, Rp, mu, v)
    return ft - target
