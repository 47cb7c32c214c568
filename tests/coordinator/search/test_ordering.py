"""The successor order (``[search] order``): the paper's permutation and the object prior."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from locoman.common.contact_rules import impossible_switches
from locoman.common.errors import ScenarioError
from locoman.common.modes import Mode, Prefix, initial_mode, is_goal_mode, successors
from locoman.common.scenario import SearchSettings
from locoman.common.scenario_files import parse_scenario
from locoman.coordinator.search.mcts import Search
from locoman.coordinator.search.ordering import (
    GOAL,
    HELD,
    LAUNCH,
    OTHER,
    REFUSED,
    SUPPORT,
    TOUCH,
    UNHELD,
    changes_stance,
    draw_order,
    rank,
    stance_rank,
    statics_rank,
)
from tests.coordinator.fakes import kin_result
from tests.paper import paper_scenario, paper_text

S2 = paper_scenario("scenario2")
TEXT = paper_text("scenario2")
C0 = initial_mode(S2)
OBJECT = dataclasses.replace(S2, search=dataclasses.replace(S2.search, order="object"))
STATICS = dataclasses.replace(S2, search=dataclasses.replace(S2.search, order="statics"))
STANCE = dataclasses.replace(S2, search=dataclasses.replace(S2.search, order="stance"))


def _mode(**changes: str) -> Mode:
    text = C0.format()
    for name, state in changes.items():
        old = next(p for p in text.split(",") if p.startswith(name + "="))
        text = text.replace(old, f"{name}={state}")
    return Mode.parse(text, S2)


def _rng(seed: int = 0) -> np.random.Generator:
    return np.random.Generator(np.random.PCG64(seed))


def test_rank_reads_what_the_switch_does_to_the_object():
    """Support released → 0; a palm grasps the box on the floor → 1; a foot only → 2."""
    lift = _mode(left_hand="box_left:stick", right_hand="box_right:stick", box_bottom="free")
    grasp = _mode(left_hand="box_left:stick")
    step = _mode(left_foot="free")
    assert rank(C0, lift, S2) == SUPPORT
    assert rank(C0, grasp, S2) == TOUCH and rank(grasp, C0, S2) == TOUCH  # and letting go
    assert rank(C0, step, S2) == OTHER


@pytest.mark.parametrize("seed", [0, 1, 7])
def test_random_is_the_plain_seeded_permutation(seed):
    """ "random" (the default) draws exactly rng.permutation(|Γ|): the paper's order."""
    succ = successors(C0, S2)
    assert S2.search.order == "random"
    expected = [int(i) for i in _rng(seed).permutation(len(succ))]
    assert draw_order(_rng(seed), C0, succ, S2) == expected


@pytest.mark.parametrize("seed", [0, 1, 7])
def test_object_sorts_the_same_permutation_by_rank(seed):
    """ "object": every successor once, ranks non-decreasing, random order kept per group."""
    succ = successors(C0, S2)
    plain = draw_order(_rng(seed), C0, succ, S2)
    order = draw_order(_rng(seed), C0, succ, OBJECT)
    ranks = [rank(C0, succ[i], S2) for i in order]
    assert sorted(order) == list(range(len(succ))) and ranks == sorted(ranks)
    for group in (SUPPORT, TOUCH, OTHER):
        assert [i for i in order if rank(C0, succ[i], S2) == group] == [
            i for i in plain if rank(C0, succ[i], S2) == group
        ]
    assert set(ranks) == {SUPPORT, TOUCH, OTHER}


def test_statics_rank_reads_whether_the_box_can_be_held():
    """Goal → 0; both palms let go of a lifted box → 1 (it flies); a two-palm lift or a
    foot step → 2; one palm alone under a free box, or the box leaving the floor with
    nothing on it (it falls from rest) → 3."""
    lift = _mode(left_hand="box_left:stick", right_hand="box_right:stick", box_bottom="free")
    throw = _mode(box_bottom="free")
    place = _mode(box_bottom="tabletop:stick")
    one = _mode(left_hand="box_left:stick", box_bottom="free")
    assert statics_rank(lift, place, S2) == GOAL
    assert statics_rank(lift, throw, S2) == LAUNCH
    assert statics_rank(one, throw, S2) == LAUNCH  # a one-palm shove lets go too
    assert statics_rank(C0, lift, S2) == HELD
    assert statics_rank(C0, _mode(left_foot="free"), S2) == HELD
    assert statics_rank(throw, _mode(box_bottom="free", left_foot="free"), S2) == HELD
    assert statics_rank(C0, one, S2) == UNHELD
    assert statics_rank(C0, throw, S2) == UNHELD


def test_statics_rank_puts_a_switch_no_configuration_satisfies_last():
    """The box bottom from the floor straight onto the tabletop is a goal mode that no
    configuration reaches (the switch keeps the floor contact at q_1): REFUSED, after
    every other group, and the worker's rule agrees."""
    straight = _mode(
        left_hand="box_left:stick", right_hand="box_right:stick", box_bottom="tabletop:stick"
    )
    grasp = _mode(left_hand="box_left:stick", right_hand="box_right:stick")
    assert statics_rank(C0, straight, S2) == statics_rank(grasp, straight, S2) == REFUSED
    assert REFUSED > max(GOAL, LAUNCH, HELD, UNHELD)
    assert impossible_switches(S2, Prefix((grasp, straight)))
    assert statics_rank(LIFT, _mode(box_bottom="tabletop:stick"), S2) == GOAL


LIFT = _mode(left_hand="box_left:stick", right_hand="box_right:stick", box_bottom="free")


def _sorted_by(seed: int, scenario, key) -> tuple[list, list[int]]:
    """The order ``scenario``'s rule draws for the lift's successors, checked to be the
    random permutation sorted stably by ``key``: every successor once, keys
    non-decreasing, the random order kept inside each key. Returns (keys, order)."""
    succ = successors(LIFT, S2)
    plain = draw_order(_rng(seed), LIFT, succ, S2)
    order = draw_order(_rng(seed), LIFT, succ, scenario)
    keys = [key(LIFT, succ[i], S2) for i in order]
    assert sorted(order) == list(range(len(succ))) and keys == sorted(keys)
    for k in set(keys):
        assert [i for i in order if key(LIFT, succ[i], S2) == k] == [
            i for i in plain if key(LIFT, succ[i], S2) == k
        ]
    return keys, order


@pytest.mark.parametrize("seed", [0, 1, 7])
def test_statics_sorts_the_same_permutation_by_its_rank(seed):
    """ "statics": every successor once, ranks non-decreasing, random order kept per group."""
    ranks, _ = _sorted_by(seed, STATICS, statics_rank)
    assert set(ranks) == {GOAL, LAUNCH, HELD, UNHELD}


def test_changes_stance_reads_whether_a_foot_switches():
    """A foot lifted or put down changes the stance; a grasp, a lift or a placement does not."""
    lift = _mode(left_hand="box_left:stick", right_hand="box_right:stick", box_bottom="free")
    step = _mode(left_foot="free")
    assert changes_stance(C0, step, S2) and changes_stance(step, C0, S2)
    assert not changes_stance(C0, lift, S2)
    assert not changes_stance(lift, _mode(box_bottom="tabletop:stick"), S2)
    assert changes_stance(lift, _mode(box_bottom="tabletop:stick", right_foot="free"), S2)


@pytest.mark.parametrize("seed", [0, 1, 7])
def test_stance_sorts_by_statics_then_puts_steps_after_the_rest(seed):
    """ "stance": every successor once, keys non-decreasing (the statics group first, then
    feet kept before feet changed), the random order kept inside each key."""
    keys, order = _sorted_by(seed, STANCE, stance_rank)
    assert {k[1] for k in keys} == {False, True}  # both kinds occur, so the sort is tested
    lift, succ = LIFT, successors(LIFT, S2)
    # the statics groups alone are in the statics order's sequence
    statics = draw_order(_rng(seed), lift, succ, STATICS)
    assert [statics_rank(lift, succ[i], S2) for i in order] == [
        statics_rank(lift, succ[i], S2) for i in statics
    ]


def test_the_search_draws_the_root_order_by_the_rule():
    """Search.start uses the scenario's rule: the root's order under "object" is ranked."""
    succ = successors(C0, S2)
    root = Search(OBJECT, 10, 3, 1.0, seed=3).start()
    assert root.order == draw_order(_rng(3), C0, succ, OBJECT)
    assert Search(S2, 10, 3, 1.0, seed=3).start().order == draw_order(_rng(3), C0, succ, S2)


def test_order_is_read_from_the_file_and_checked():
    """[search] order is parsed (default random); a bad value is one line with the options."""
    assert parse_scenario(TEXT.replace('order = "random"', 'order = "object"')).search.order == (
        "object"
    )
    assert parse_scenario(TEXT.replace('order = "random"', "")).search.order == "random"
    with pytest.raises(ScenarioError) as err:
        parse_scenario(TEXT.replace('order = "random"', 'order = "best"'), source="bad.toml")
    text = str(err.value)
    assert (
        text.startswith("bad.toml: search.order: ")
        and "valid: random, object, statics, stance" in text
    )
    assert "\n" not in text
    with pytest.raises(ScenarioError, match="valid: random, object"):
        SearchSettings(3, 1.0, 10, 3, 0, order="greedy")
    with pytest.raises(ScenarioError, match="must be true or false"):
        SearchSettings(3, 1.0, 10, 3, 0, goal_only_at_limit="yes")
    flag = "goal_only_at_limit = false"
    assert flag in TEXT and parse_scenario(TEXT).search.goal_only_at_limit is False
    on = parse_scenario(TEXT.replace(flag, "goal_only_at_limit = true"))
    assert on.search.goal_only_at_limit is True
    assert parse_scenario(TEXT.replace(flag, "")).search.goal_only_at_limit is False


def _first_child_order(scenario, depth_limit: int) -> tuple[list[int], tuple[Mode, ...]]:
    search = Search(scenario, 50, depth_limit, 1.0, seed=2)
    search.index(search.start(), 1)
    expand = search.choose()
    rec = search.record_kin(expand.parent, expand.prefix, kin_result(expand.prefix.format()))
    return rec.node.order, successors(rec.node.mode, scenario)


def test_a_node_above_the_limit_tries_goal_modes_only():
    """With goal_only_at_limit = true, one step above the depth limit the order holds
    exactly Γ's goal modes; by default (the paper's rule), and deeper above the limit,
    all of Γ."""
    goal_only = dataclasses.replace(
        S2, search=dataclasses.replace(S2.search, goal_only_at_limit=True)
    )
    order, succ = _first_child_order(goal_only, depth_limit=2)
    goals = {i for i, m in enumerate(succ) if is_goal_mode(m, S2)}
    assert set(order) == goals and 0 < len(goals) < len(succ)
    assert not S2.search.goal_only_at_limit
    assert sorted(_first_child_order(S2, depth_limit=2)[0]) == list(range(len(succ)))
    assert sorted(_first_child_order(goal_only, depth_limit=3)[0]) == list(range(len(succ)))
    root = Search(goal_only, 50, 1, 1.0, seed=2).start()
    assert all(is_goal_mode(m, S2) for m in (successors(C0, S2)[i] for i in root.order))
