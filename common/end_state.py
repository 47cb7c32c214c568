"""How a goal sequence ends: the rules problem (10) and the validator share.

* **Arrival** (terminal condition of problem (10), the validator's goal checks): the
  box is *placed* when some robot interface touches it in the last stage c_{K-1} —
  then it is at rest at the last knot — and *landed* when nothing of the robot
  touches it in c_{K-1} (it flew) — then it may not move up, its horizontal speed
  must be one the tabletop's friction stops on the top, and its spin is bounded.
* **Robot at rest** at the last knot (v_N = 0) unless ``[goal] robot_at_rest = false``.
* **Integrated momentum balance**: between knots, the momentum change of the robot
  (and of the box) must match the impulse of the wrenches to within ``DRIFT`` of the
  weight [N] and ``DRIFT``·weight·``DRIFT_LEVER`` [N·m].

Units: [m], [s], [N], [N·m].
"""

from __future__ import annotations

from enum import StrEnum

from common.modes import Mode
from common.scenario import Scenario

#: Largest integrated momentum-balance error per interval, as a fraction of the weight.
DRIFT = 0.05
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
