"""Validation at the door: run and coordinator parameters, and runs that cannot start."""

from __future__ import annotations

import re

import pytest

from locoman.common.errors import LocomanError, ParameterError, ScenarioError
from locoman.common.robot.urdf import joint_names
from locoman.coordinator import params, store
from locoman.coordinator.params import SEED_RANGE


@pytest.mark.parametrize("seed", [SEED_RANGE[0], SEED_RANGE[1]])
def test_seed_range_edges_are_accepted(seed):
    """0 and 2**63 - 1 are valid seeds (numpy's PCG64 takes them, SQLite stores them)."""
    import numpy as np

    assert params.run_params("scenario1", seed=seed).seed == seed
    np.random.Generator(np.random.PCG64(seed))


@pytest.mark.parametrize(
    "kwargs",
    [
        {"seed": -1},
        {"seed": 2**63},
        {"seed": 99999999999999999999999},
        {"iterations": 0},
        {"iterations": 10**7 + 1},
        {"depth": 0},
        {"depth": 33},
        {"beta": float("nan")},
        {"beta": -1.0},
    ],
)
def test_out_of_range_run_parameters_are_refused(kwargs):
    """Each out-of-range run parameter is a ParameterError naming the option's range."""
    with pytest.raises(ParameterError, match=r"must be"):
        params.run_params("scenario1", **kwargs)


@pytest.mark.parametrize(
    "args",
    [(-1, 1800, 3, 15), (120, 0, 3, 15), (float("inf"), 1, 3, 15), (1, 1, 0, 15), (1, 1, 3, 0.5)],
)
def test_out_of_range_coordinator_parameters_are_refused(args):
    """Job leases must be > 0 and finite, attempts 1..100, the DB lease 1..3600 s."""
    with pytest.raises(ParameterError):
        params.coordinator_params(*args)


def test_locked_joints_are_checked_against_the_robot_model(tmp_path):
    """An unknown locked joint is refused naming the field and the valid joints."""
    text = re.sub(
        r"(?m)^locked_joints = .*$",
        'locked_joints = ["no_such_joint"]',
        params.run_params("scenario1").scenario.text,
    )
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ScenarioError, match="robot.locked_joints.*no_such_joint.*left_hip"):
        params.run_params(path)


def test_urdf_joints_are_the_pinocchio_joints():
    """The URDF's movable joints (read without pinocchio) are the model's joints."""
    from locoman.common.robot import load_robot

    assert joint_names() == load_robot().joint_names


def test_a_run_that_cannot_start_is_failed_and_the_others_go_on(coordinator):
    """A queued row with seed -1 (written by an older version) is marked failed with its
    reason on pickup; a good run queued after it starts."""
    c = coordinator()
    with c.engine.begin() as conn:
        good = params.run_params("scenario1", iterations=3)
        bad_id = store.insert_run(conn, "scenario1", good.scenario.text, 3, 3, 1.0, -1)
        good_id = store.insert_run(conn, "scenario1", good.scenario.text, 3, 3, 1.0, 0)
    c.pickup()
    with c.engine.begin() as conn:
        bad, ok = store.get_run(conn, bad_id), store.get_run(conn, good_id)
    assert bad["status"] == "failed" and "--seed must be an integer" in bad["reason"]
    assert ok["status"] == "running" and good_id in c.scheduler.runs
    assert isinstance(ParameterError("x"), LocomanError)


def test_search_rules_are_chosen_per_run_and_recorded():
    """--order / --expansion add their lines to the run's scenario text (so the run row
    records them) and leave every other line; unknown values are one line listing the
    valid ones."""
    from locoman.common.scenario_files import resolve
    from locoman.common.search_rules import with_search

    p = params.run_params("scenario1", order="statics", expansion="full")
    assert (p.scenario.search.order, p.scenario.search.expansion) == ("statics", "full")
    assert p.scenario.search.rules == "custom"
    base = resolve("scenario1").read_text().splitlines()
    added = [line for line in p.scenario.text.splitlines() if line not in base]
    assert sorted(line.split()[0] for line in added) == ["expansion", "order"]
    assert len(p.scenario.text.splitlines()) == len(base) + 2
    assert params.run_params("scenario1").scenario.search.order == "stance"
    # a bad command-line value names the option, not the scenario file
    with pytest.raises(
        ScenarioError, match=r"^--order: 'best'; valid: random, object, statics, stance$"
    ):
        params.run_params("scenario1", order="best")
    text = with_search("\n".join(base), "x.toml", order="object")
    assert 'order = "statics"' in with_search(text, "x.toml", order="statics")
    with pytest.raises(
        ScenarioError, match=r"no \[search\] rule 'depth'; valid: rules, expansion, order"
    ):
        with_search(text, "x.toml", depth="3")


def test_the_goal_only_rule_is_a_toml_boolean_set_per_run():
    """--all-at-limit writes the boolean line (unquoted, so it parses as a bool),
    --goal-only-at-limit sets it back, and a non-boolean value is refused naming true,
    false."""
    from locoman.common.scenario_files import resolve
    from locoman.common.search_rules import with_search

    p = params.run_params("scenario1", goal_only_at_limit=False)
    assert p.scenario.search.goal_only_at_limit is False
    assert "goal_only_at_limit = false" in p.scenario.text
    assert params.run_params("scenario1").scenario.search.goal_only_at_limit is True
    text = with_search(p.scenario.text, "x.toml", goal_only_at_limit=True)
    assert "goal_only_at_limit = true" in text and "goal_only_at_limit = false" not in text
    bare = resolve("scenario1").read_text()
    with pytest.raises(ScenarioError, match="--goal-only-at-limit: 'yes'; valid: true, false"):
        with_search(bare, "x.toml", goal_only_at_limit="yes")


def test_a_rules_preset_sets_three_keys_and_the_keys_override_it():
    """The shipped scenes use the discovery preset; --rules paper is the paper's setting
    exactly (even over a file's own keys); a key in the file, or a flag, overrides its
    preset; an unknown preset is one line naming the valid ones."""
    from locoman.common.scenario import RULES
    from locoman.common.scenario_files import parse_scenario, resolve
    from locoman.common.search_rules import with_search

    def rules_of(search):
        return {k: getattr(search, k) for k in ("expansion", "order", "goal_only_at_limit")}

    shipped = params.run_params("scenario2").scenario.search
    assert shipped.rules == "discovery" and rules_of(shipped) == RULES["discovery"]
    paper = params.run_params("scenario1", rules="paper").scenario.search
    assert paper.rules == "paper" and rules_of(paper) == RULES["paper"]
    mixed = params.run_params("scenario1", rules="paper", order="stance").scenario.search
    assert (mixed.expansion, mixed.order, mixed.rules) == ("full", "stance", "custom")
    base = resolve("scenario1").read_text()
    own = with_search(base, "x.toml", rules="paper", order="object")
    assert parse_scenario(own).search.order == "object"  # the file's key beats its preset
    back = parse_scenario(with_search(own, "x.toml", rules="paper")).search
    assert rules_of(back) == RULES["paper"]  # --rules drops the file's own keys
    with pytest.raises(ScenarioError, match=r"^--rules: 'best'; valid: discovery, paper$"):
        params.run_params("scenario1", rules="best")
