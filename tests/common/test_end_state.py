"""How a goal sequence ends (common.end_state): placed vs landed, settling, drift bounds."""

from __future__ import annotations

import pytest

from locoman.common.end_state import Arrival, arrival, drift_bounds, settling
from locoman.common.modes import Prefix
from locoman.common.scenario_files import load_scenario, parse_scenario
from tests.common.test_modes import LIFT

FLIGHT = (
    "left_hand=free,right_hand=free,left_foot=floor:stick,right_foot=floor:stick,box_bottom=free"
)


def test_box_held_in_the_last_stage_is_placed():
    """A box held by the palms in c_{K-1} is placed; one that flew in c_{K-1} landed."""
    sc = load_scenario("scenario1")
    assert arrival(Prefix.parse(";".join(LIFT), sc).modes, sc) is Arrival.PLACED
    throw = [LIFT[0], LIFT[2], FLIGHT, LIFT[0].replace("box_bottom=floor", "box_bottom=tabletop")]
    assert arrival(Prefix.parse(";".join(throw), load_scenario("scenario2")).modes, sc) is (
        Arrival.LANDED
    )


def test_arrival_needs_a_stage():
    """A lone mode has no last stage: arrival refuses it."""
    sc = load_scenario("scenario1")
    with pytest.raises(ValueError, match="two modes"):
        arrival(Prefix.parse(LIFT[0], sc).modes, sc)


def test_drift_bounds_scale_with_weight():
    """The integrated-balance bounds are 1 % of the weight [N] and that times 0.3 m [N·m]."""
    f, m = drift_bounds(327.0)
    assert f == pytest.approx(3.27) and m == pytest.approx(3.27 * 0.3)


LANDING = LIFT[0].replace("box_bottom=floor", "box_bottom=tabletop")
ONE_FOOT = FLIGHT.replace("right_foot=floor:stick", "right_foot=free")


def test_settling_is_the_foot_the_goal_mode_puts_down_while_the_robot_rests():
    """A foot free in c_{K-1} and on the floor in c_K settles (the landing box does not);
    a foot kept or lifted does not, and nothing settles when the robot need not rest."""
    sc = load_scenario("scenario2")
    down = Prefix.parse(";".join([LIFT[0], LIFT[2], ONE_FOOT, LANDING]), sc).modes
    assert settling(down, sc) == {("right_foot", "floor")}
    kept = Prefix.parse(";".join([LIFT[0], LIFT[2], FLIGHT, LANDING]), sc).modes
    assert settling(kept, sc) == set()
    lifted = LANDING.replace("right_foot=floor:stick", "right_foot=free")
    up = Prefix.parse(";".join([LIFT[0], LIFT[2], FLIGHT, lifted]), sc).modes
    assert settling(up, sc) == set()
    moving = parse_scenario(sc.text.replace("robot_at_rest = true", "robot_at_rest = false"))
    assert not moving.goal.robot_at_rest
    assert settling(down, moving) == set()
