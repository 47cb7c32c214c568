"""Behaviour families: the labels of hand-made mode sequences of scenarios 1 and 2."""

from __future__ import annotations

import numpy as np
import pytest

from locoman.common.errors import LocomanError, ModeError, TrajectoryError
from locoman.common.families import family, roles
from locoman.common.modes import ContactState, Mode, Prefix
from locoman.common.scenario_files import load_scenario
from locoman.common.trajectory import Trajectory
from tests.common.test_modes import LIFT

S1 = load_scenario("scenario1")
S2 = load_scenario("scenario2")

FEET = "left_foot=floor:stick,right_foot=floor:stick"
INIT = LIFT[0]


def _mode(left="free", right="free", box="floor:stick", feet=FEET) -> str:
    return f"left_hand={left},right_hand={right},{feet},box_bottom={box}"


LEFT, RIGHT = "box_left:stick", "box_right:stick"
#: The box thrown: held by both hands, released into flight, landed on the table.
THROW = [INIT, _mode(LEFT, RIGHT, "free"), _mode(box="free"), _mode(box="tabletop:stick")]
ONE_LEFT = [INIT, _mode(LEFT), _mode(LEFT, box="free"), _mode(LEFT, box="tabletop:stick")]
ONE_RIGHT = [INIT, _mode(right=RIGHT), _mode(right=RIGHT, box="free")]
STEP = [INIT, _mode(LEFT, RIGHT, "free", "left_foot=free,right_foot=floor:stick"), LIFT[3]]
PUSH = [INIT, _mode(LEFT, RIGHT), _mode(LEFT, RIGHT, "tabletop:stick")]


def test_roles_come_from_the_allowed_contacts():
    """Hands touch box faces, feet only surfaces: read from the scenario, not from names."""
    r = roles(S1)
    assert r.hands == ("left_hand", "right_hand") and r.feet == ("left_foot", "right_foot")
    assert "box_bottom" in r.objects and r.surfaces == {"floor", "tabletop"}


def test_two_hand_lift():
    """Scenario 1's lift-and-place (both palms, box off the floor, on the table)."""
    assert family(Prefix.parse(";".join(LIFT), S1), S1) == "two-hand lift"
    assert family(";".join(LIFT), S1) == family(LIFT, S1) == "two-hand lift"


def test_one_hand_left_and_right():
    """One palm on the box names its side: one-hand (left) lift, one-hand (right) lift."""
    assert family(ONE_LEFT, S1) == "one-hand (left) lift"
    assert family(ONE_RIGHT, S1) == "one-hand (right) lift"


def test_two_hand_throw():
    """Scenario 2: a mode where the box touches nothing at all makes it a throw."""
    assert family(THROW, S2) == "two-hand throw"
    assert family(THROW[:2] + [_mode(LEFT, box="free")], S2) == "two-hand lift"


def test_a_foot_lifted():
    """Without a trajectory, a foot free in a mode before c_K appends ', foot lifted'; one
    released only in the goal mode c_K (the last knot alone) does not."""
    assert family(STEP, S1) == "two-hand lift, foot lifted"
    assert family([INIT, _mode(feet="left_foot=floor:stick,right_foot=free")], S1) == (
        "no-hand rest"
    )


def test_push_and_rest():
    """A box on a surface in every mode: push if a hand touches it, rest if none does."""
    assert family(PUSH, S1) == "two-hand push"
    assert family([INIT], S1) == "no-hand rest"


def test_the_label_reads_the_modes_not_the_chain():
    """Γ is not checked: a sequence jumping several interfaces still gets its label."""
    assert family([INIT, _mode(LEFT, RIGHT, "free")], S1) == "two-hand lift"


def _trajectory(modes: list[str], scenario) -> Trajectory:
    """A placeholder trajectory (1 knot per stage) carrying the given modes."""
    k, ni, n = len(modes) - 1, len(scenario.active), len(modes) - 1
    pose = np.tile([0.0, 0, 0, 0, 0, 0, 1], (n + 1, 1))
    return Trajectory(
        t=np.arange(n + 1, dtype=float),
        q=np.tile([0.0, 0, 0, 0, 0, 0, 1, 0], (n + 1, 1)),
        v=np.zeros((n + 1, 7)),
        h=np.zeros((n + 1, 6)),
        object_pose=pose,
        object_twist=np.zeros((n + 1, 6)),
        wrenches=np.zeros((n, ni, 6)),
        contact_points=np.zeros((n, ni, 3)),
        interfaces=scenario.active,
        mode_index=np.arange(n),
        modes=tuple(modes),
        durations=np.ones(k),
        scenario=scenario.text,
    )


def test_the_trajectory_decides_whether_a_free_foot_leaves_the_floor():
    """A free foot lifts only if its contact point rises over FOOT_CLEARANCE while its
    mode leaves it free: 2 cm up counts, 5 mm does not, 2 cm up while in contact does not."""
    import dataclasses

    from locoman.common.families import FOOT_CLEARANCE

    base = _trajectory(STEP, S1)
    foot = S1.active.index("left_foot")

    def raised(interval: int, dz: float) -> Trajectory:
        P = np.array(base.contact_points)
        P[interval, foot, 2] += dz
        return dataclasses.replace(base, contact_points=P)

    assert family(STEP, S1, base) == "two-hand lift"  # free at zero force, on the floor
    assert family(STEP, S1, raised(1, 2 * FOOT_CLEARANCE)) == "two-hand lift, foot lifted"
    assert family(STEP, S1, raised(1, FOOT_CLEARANCE / 2)) == "two-hand lift"
    held = [INIT, _mode(LEFT, RIGHT, "free"), LIFT[3]]  # the same, the foot in contact
    on_floor = dataclasses.replace(raised(1, 2 * FOOT_CLEARANCE), modes=tuple(held))
    assert family(held, S1, on_floor) == "two-hand lift"


def test_a_trajectory_must_be_of_the_sequence():
    """A trajectory of the same modes changes nothing; one of other modes is refused."""
    assert family(THROW, S2, _trajectory(THROW, S2)) == "two-hand throw"
    with pytest.raises(TrajectoryError, match="not the labelled sequence"):
        family(LIFT, S1, _trajectory(THROW, S1))
    with pytest.raises(TrajectoryError, match="expected a Trajectory"):
        family(LIFT, S1, "traj.npz")


@pytest.mark.parametrize(
    ("value", "match"),
    [
        ("", "empty sequence"),
        ([], "non-empty list of modes"),
        (None, "non-empty list of modes"),
        ([INIT, 3], "mode 1: expected a Mode"),
        ([INIT, INIT.replace("left_hand=free", "left_hand=box_right:stick")], "mode 1: "),
        ("left_hand=free", "missing interfaces"),
    ],
)
def test_bad_input_is_refused(value, match):
    """Bad sequences raise ModeError (a LocomanError) with a one-line message."""
    with pytest.raises(ModeError, match=match) as err:
        family(value, S1)
    assert isinstance(err.value, LocomanError) and "\n" not in str(err.value)


def test_hand_made_modes_are_checked_against_the_scenario():
    """A Mode of other interfaces, a disallowed contact or no Scenario is refused."""
    wrong = Mode((ContactState("left_hand"),))
    with pytest.raises(ModeError, match="not the scenario's active ones"):
        family([wrong], S1)
    init = Mode.parse(INIT, S1)
    bad = Mode((ContactState("left_hand", "floor", "stick"), *init.states[1:]))
    with pytest.raises(ModeError, match="not an allowed contact"):
        family([init, bad], S1)
    with pytest.raises(ModeError, match="expected a Scenario"):
        family(LIFT, "scenario1")


def test_a_box_pushed_across_the_table_is_a_push():
    """table_push: palms on the near face while the box slides on the top, then sticks: push."""
    from tests.workers.test_trajopt_sliding import PUSH

    assert family(";".join(PUSH), load_scenario("table_push")) == "two-hand push"


def test_a_box_slid_nearer_the_robot_is_a_drag():
    """floor_drag: palms on its sides while the box slides on the floor, then stops: a
    drag, since its goal is nearer the robot; a push is not turned into one."""
    drag = load_scenario("floor_drag")
    slide = [INIT, _mode(LEFT, RIGHT, "floor:slide"), _mode(LEFT, RIGHT), INIT]
    assert family(slide, drag) == "two-hand drag"
    assert family([INIT, _mode(LEFT, RIGHT), INIT], drag) == "two-hand push"  # never slides
    assert family(slide[:2] + [_mode(LEFT, RIGHT, "free"), INIT], drag) == "two-hand lift"


def test_the_trajectory_decides_push_or_drag():
    """With a trajectory, the box's displacement in the sliding stages decides: 10 cm
    toward the robot is a drag, 10 cm away a push, a move in a stick stage counts not."""
    import dataclasses

    drag = load_scenario("floor_drag")
    slide = [INIT, _mode(LEFT, RIGHT, "floor:slide"), _mode(LEFT, RIGHT), INIT]
    base = _trajectory(slide, drag)  # intervals 0, 1, 2 in stages c_0, c_1, c_2

    def moved(interval: int, dx: float) -> Trajectory:
        P = np.array(base.object_pose)
        P[interval + 1 :, 0] += dx
        return dataclasses.replace(base, object_pose=P)

    assert family(slide, drag, moved(1, -0.10)) == "two-hand drag"
    assert family(slide, drag, moved(1, +0.10)) == "two-hand push"
    assert family(slide, drag, moved(2, -0.10)) == "two-hand push"  # c_2 sticks
