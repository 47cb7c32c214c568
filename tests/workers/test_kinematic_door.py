"""The door's clearance check agrees with problem (8): a scene it refuses has no successor."""

from __future__ import annotations

from locoman.common import door
from locoman.common.modes import Prefix, initial_mode, successors
from locoman.common.scenario_files import parse_scenario, resolve
from locoman.workers.kinematic import solve_prefix

BASE = resolve("scenario1").read_text(encoding="utf-8")


def _scene(x: str):
    return parse_scenario(BASE.replace("initial_position = [0.27,", f"initial_position = [{x},"))


def _lift_a_foot(scenario):
    c0 = initial_mode(scenario)
    c1 = next(
        c
        for c in successors(c0, scenario)
        if c["left_foot"].free
        and sum(a != b for a, b in zip(c.states, c0.states, strict=True)) == 1
    )
    return Prefix((c0, c1))


def test_a_box_the_door_refuses_makes_even_a_foot_lift_infeasible():
    """The box 10.5 mm from the table (refused: problem (8)'s box-table row is below the
    margin) makes lifting a foot infeasible; 1 cm further back both accept it."""
    refused, accepted = _scene("0.2895"), _scene("0.28")
    assert not door.inspect(refused).ok and door.inspect(accepted).ok
    assert not solve_prefix(refused, _lift_a_foot(refused)).feasible
    assert solve_prefix(accepted, _lift_a_foot(accepted)).feasible
