"""How a goal sequence ends: the rules problem (10) and the validator share.

* **Arrival** (terminal condition of problem (10), the validator's goal checks): the
  box is *placed* when some robot interface touches it in the last stage c_{K-1} —
  then it is at rest at the last knot — and *landed* when nothing of the robot
  touches it in c_{K-1} (it flew) — then it may not move up, its horizontal speed
  must be one the tabletop's friction stops on the top, and its spin is bounded.
* **Robot at rest** at the last knot (v_N = 0) unless ``[goal] robot_at_rest = false``.
* **Settling**: at rest v_N = 0, so the semi-implicit Euler rule puts q_N = q_{N-1}. A
  contact that c_K makes between the robot and a fixed surface (a lifted foot put down
  as the sequence ends) therefore already touches at knot N − 1, unloaded (its stage
  c_{K-1} leaves it free): that knot is checked with those contacts exempt too.
* **Integrated momentum balance**: between knots, the momentum change of the robot
  (and of the box) must match the impulse of the wrenches to within ``DRIFT`` of the
  weight [N] and ``DRIFT``·weight·``DRIFT_LEVER`` [N·m].

Units: [m], [s], [N], [N·m].
"""

from __future__ import annotations

from enum import StrEnum

from locoman.common.modes import Mode
from locoman.common.scenario import Scenario

#: Largest integrated momentum-balance error per interval, as a fraction of the weight.
DRIFT = 0.01
#: Lever [m] that turns the force bound into the moment bound.
DRIFT_LEVER = 0.3
#: Largest speed [m/s, rad/s] of a body "at rest" at the last knot (any component).
REST_SPEED = 1e-3
#: Largest box angular speed [rad/s] of a landing.
LANDING_SPIN = 1.0


class Arrival(StrEnum):
    """How the box reaches the goal surface."""

    PLACED = "placed"  # a robot interface touches the box in c_{K-1}
    LANDED = "landed"  # nothing of the robot touches it in c_{K-1}: it flew


def holds_box(mode: Mode, scenario: Scenario) -> bool:
    """Whether some robot interface touches the box in ``mode``."""
    return any(
        not st.free
        and scenario.interface(st.interface).body == "robot"
        and scenario.interface(st.partner).body == "object"
        for st in mode.states
    )


def arrival(modes: tuple[Mode, ...] | list[Mode], scenario: Scenario) -> Arrival:
    """The arrival of a sequence c_0..c_K (K ≥ 1), decided by its last stage c_{K-1}."""
    if len(modes) < 2:
        raise ValueError("a sequence with stages has at least two modes (c_0..c_K)")
    return Arrival.PLACED if holds_box(modes[-2], scenario) else Arrival.LANDED


def drift_bounds(weight: float) -> tuple[float, float]:
    """(force [N], moment [N·m]) bound of the integrated balance of a body of ``weight`` [N]."""
    return DRIFT * weight, DRIFT * weight * DRIFT_LEVER


def settling(modes: tuple[Mode, ...] | list[Mode], scenario: Scenario) -> set[tuple[str, str]]:
    """(interface, partner) contacts c_K makes between the robot and a fixed surface
    (floor, table) that c_{K-1} leaves free, when the robot ends at rest; else empty.

    With v_N = 0 the last interval does not move the robot (q_N = q_{N-1}), so these
    contacts touch at knot N − 1 as well: knot N − 1's collision rows and checks exempt
    them as knot N's do. A contact of a moving body (the landing box) is not among them.
    """
    if not scenario.goal.robot_at_rest or len(modes) < 2:
        return set()
    prev, last = modes[-2], modes[-1]
    out = set()
    for st in last.states:
        if st.free or prev[st.interface].partner == st.partner:
            continue
        a, b = scenario.interface(st.interface), scenario.interface(st.partner)
        if a.body == "robot" and b.body in ("floor", "table"):
            out.add((st.interface, st.partner))
    return out
