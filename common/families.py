"""Behaviour families: a short label of what a mode sequence c_0..c_K does with the box.

The label is computed from the mode sequence and the scenario; a trajectory, when
given, must be the trajectory of that sequence (same interfaces, same modes) and decides
the one thing the modes cannot: whether a foot that is *free* (carries no wrench) also
*leaves the floor*. The box needs no such check: in a mode where nothing touches it, it
is ballistic, and the validator has checked that the trajectory obeys its modes. Grammar::

    <hands> <manoeuvre>[, foot lifted]

Hands, feet and support contacts are the scenario's roles (``common.roles``: from its
interfaces and allowed contacts, not from names).

* ``<hands>``: the hands that touch the box in some mode: ``two-hand``,
  ``one-hand (<side>)`` with ``<side>`` the hand's interface name without its
  ``_hand`` ending (``left_hand`` → ``left``), ``no-hand``, or ``<n>-hand`` for n > 2.
* ``<manoeuvre>``, the first that holds:
  ``throw``: in some mode the box touches nothing (no hand, no surface): it flies;
  ``lift``: in some mode the box has no support contact (hands alone hold it);
  ``push`` / ``drag``: the box keeps a support contact in every mode, a hand touches
  it, and in some mode it slides on its support (every support contact ``slide``):
  ``drag`` when the slide brings it nearer the robot, ``push`` when it takes it away
  or never slides (a push its stick contact resists);
  ``rest``: nothing but its supports ever touches the box.

  Nearer or away: the box's horizontal displacement D over the modes that slide it,
  along u, the direction from the robot's start (``robot.base_xy``) to the box's start.
  D is what the trajectory does in the intervals of those modes when one is given;
  without one it is from the box's start to the goal region's centre. ``drag`` when
  D·u < 0.
* ``, foot lifted``: some foot leaves the floor. With a trajectory: during an interval
  whose mode leaves the foot free, its contact point rises more than ``FOOT_CLEARANCE``
  above where it stood at t = 0 (a foot released only in the goal mode c_K, which holds
  at the last knot alone, or free but resting at zero force, is not lifted). Without
  one: some foot is free in some mode before c_K (what the modes allow).

Examples: ``two-hand lift``, ``one-hand (left) lift``, ``two-hand throw``,
``two-hand lift, foot lifted``. A bad input raises ``ModeError`` (the sequence or the
scenario) or ``TrajectoryError`` (a trajectory of another sequence), in one line.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from locoman.common.errors import ModeError, TrajectoryError
from locoman.common.modes import Mode, Prefix
from locoman.common.roles import object_contacts, roles
from locoman.common.scenario import Scenario
from locoman.common.trajectory import Trajectory

MANOEUVRES = ("throw", "lift", "push", "drag", "rest")
FOOT_LIFTED = ", foot lifted"
#: a free foot whose contact point rises more than this above its start has left the floor [m]
FOOT_CLEARANCE = 0.01


def family(
    prefix_or_modes: Prefix | Sequence[Mode | str] | str,
    scenario: Scenario,
    trajectory: Trajectory | None = None,
) -> str:
    """The behaviour family of a mode sequence (grammar in the module docstring).

    ``prefix_or_modes``: a ``Prefix``, a list of ``Mode`` or mode texts, or the text
    form ``M0;M1;...`` (Γ is not checked: any sequence of valid modes has a label).
    """
    modes = _modes(prefix_or_modes, scenario)
    if trajectory is not None:
        _check_trajectory(trajectory, modes, scenario)
    r = roles(scenario)
    used = [h for h in r.hands if any(_touch(m, h, r.objects) for m in modes)]
    touched = [object_contacts(m, scenario) for m in modes]
    if any(not c.faces for c in touched):
        manoeuvre = "throw"
    elif any(not c.supports for c in touched):
        manoeuvre = "lift"
    elif used:
        slides = [c.supports > 0 and not c.stuck for c in touched]
        manoeuvre = "drag" if _nearer(slides, scenario, trajectory) else "push"
    else:
        manoeuvre = "rest"
    if trajectory is None:
        lifted = any(m[f].free for m in modes[:-1] for f in r.feet)
    else:
        lifted = any(_leaves_floor(trajectory, modes, f) for f in r.feet)
    return f"{_hands(used)} {manoeuvre}" + (FOOT_LIFTED if lifted else "")


def _nearer(slides: list[bool], scenario: Scenario, trajectory: Trajectory | None) -> bool:
    """Whether the modes flagged in ``slides`` bring the box nearer the robot (D·u < 0,
    module docstring)."""
    if not any(slides):
        return False
    start = np.asarray(scenario.box.initial_position[:2], dtype=float)
    u = start - np.asarray(scenario.robot.base_xy, dtype=float)
    if trajectory is None:
        g = scenario.goal
        if g is None:
            return False
        d = np.array([np.mean(g.region_x), np.mean(g.region_y)]) - start
    else:
        xy = trajectory.object_pose[:, :2]
        stage = trajectory.mode_index.astype(int)  # interval i lies in stage c_k, k = stage[i]
        sliding = np.array([slides[k] for k in stage], dtype=bool)
        d = (np.diff(xy, axis=0) * sliding[:, None]).sum(axis=0)
    return bool(float(d @ u) < 0.0)


def _leaves_floor(traj: Trajectory, modes: tuple[Mode, ...], foot: str) -> bool:
    """Whether ``foot`` rises more than ``FOOT_CLEARANCE`` [m] above its start during an
    interval whose mode (c_k for stage k, as the validator reads it) leaves it free."""
    k = traj.interfaces.index(foot)
    z = traj.contact_points[:, k, 2]
    free = [modes[int(s)][foot].free for s in traj.mode_index]
    return bool(any(f and zi - z[0] > FOOT_CLEARANCE for f, zi in zip(free, z, strict=True)))


def _hands(used: list[str]) -> str:
    if not used:
        return "no-hand"
    if len(used) == 1:
        name = used[0]
        return f"one-hand ({name.removesuffix('_hand') or name})"
    return "two-hand" if len(used) == 2 else f"{len(used)}-hand"


def _touch(mode: Mode, interface: str, others: frozenset[str]) -> bool:
    """Whether ``interface`` is in contact with one of ``others`` in ``mode``."""
    return mode[interface].partner in others


def _modes(value, scenario: Scenario) -> tuple[Mode, ...]:
    if not isinstance(scenario, Scenario):
        raise ModeError(f"family: expected a Scenario, got {type(scenario).__name__}")
    if isinstance(value, Prefix):
        modes = value.modes
    elif isinstance(value, str):
        modes = Prefix.parse(value, scenario, check_chain=False).modes
    elif isinstance(value, Sequence) and value:
        modes = tuple(_mode(item, k, scenario) for k, item in enumerate(value))
    else:
        raise ModeError(
            "family: expected a Prefix, a non-empty list of modes or 'M0;M1;...', "
            f"got {value!r:.60}"
        )
    for k, mode in enumerate(modes):
        if mode.interfaces != scenario.active:
            raise ModeError(
                f"mode {k}: interfaces {', '.join(mode.interfaces)} are not the scenario's "
                f"active ones ({', '.join(scenario.active)})"
            )
        for s in mode.states:
            if not s.free and (s.partner, s.type) not in scenario.allowed.get(s.interface, ()):
                raise ModeError(f"mode {k}: {s.format()} is not an allowed contact")
    return modes


def _mode(item, k: int, scenario: Scenario) -> Mode:
    if isinstance(item, Mode):
        return item
    if isinstance(item, str):
        try:
            return Mode.parse(item, scenario)
        except ModeError as exc:
            raise ModeError(f"mode {k}: {exc}") from None
    raise ModeError(f"mode {k}: expected a Mode or its text form, got {type(item).__name__}")


def _check_trajectory(traj: Trajectory, modes: tuple[Mode, ...], scenario: Scenario) -> None:
    if not isinstance(traj, Trajectory):
        raise TrajectoryError(f"family: expected a Trajectory, got {type(traj).__name__}")
    if traj.interfaces != scenario.active:
        raise TrajectoryError(
            "family: the trajectory's interfaces are not the scenario's active ones"
        )
    if traj.modes != tuple(m.format() for m in modes):
        raise TrajectoryError("family: the trajectory's modes are not the labelled sequence")
