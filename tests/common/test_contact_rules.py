"""Structural rules of problem (8) that need no solve (``common.contact_rules``)."""

from __future__ import annotations

import pytest

from locoman.common.contact_rules import impossible_switches
from locoman.common.modes import Prefix
from locoman.common.scenario_files import load_scenario
from tests.workers.test_kinematic import GRASP_THEN_PLACE, LIFT, SWITCH, THROW

S1, S2 = load_scenario("scenario1"), load_scenario("scenario2")


def _prefix(scenario, modes):
    return Prefix.parse(";".join(modes), scenario)


@pytest.mark.parametrize("scenario", [S1, S2], ids=["scenario1", "scenario2"])
def test_floor_to_tabletop_directly_is_impossible(scenario):
    """A box face cannot lie on the floor and on a tabletop above it at once: the direct
    switch is named with its interface, both partners and the transition."""
    (msg,) = impossible_switches(scenario, _prefix(scenario, SWITCH))
    assert msg.startswith("box_bottom cannot touch floor and tabletop at once at q_1")
    (msg,) = impossible_switches(scenario, _prefix(scenario, GRASP_THEN_PLACE))
    assert "at q_2" in msg


@pytest.mark.parametrize("modes", [LIFT, THROW, LIFT[:3]], ids=["lift", "throw", "grasp"])
def test_a_release_between_the_supports_is_possible(modes):
    """Sequences that free the box between its supports (the lift, the throw) pass."""
    assert impossible_switches(S2, _prefix(S2, modes)) == []
