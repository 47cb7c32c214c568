"""Contact states, modes, prefixes and Γ (eq. 1-3, 11, 12) over the shipped scenarios."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from locoman.common.errors import ModeError
from locoman.common.modes import (
    ContactState,
    Mode,
    Prefix,
    all_modes,
    consistent_interfaces,
    describe,
    initial_mode,
    is_goal_mode,
    successors,
)
from locoman.common.scenario_files import load_scenario

S1 = load_scenario("scenario1")
MODES = all_modes(S1)
mode_st = st.sampled_from(MODES)


@given(mode_st)
def test_text_round_trip(mode):
    """Formatting a mode and parsing it back gives the same mode."""
    assert Mode.parse(mode.format(), S1) == mode


@given(st.lists(mode_st, min_size=1, max_size=5))
def test_sequence_round_trip(modes):
    """A sequence's text form round-trips (without the successor-chain check)."""
    p = Prefix(tuple(modes))
    assert Prefix.parse(p.format(), S1, check_chain=False) == p


@given(st.permutations(range(5)), mode_st)
def test_parse_accepts_any_interface_order(order, mode):
    """Parsing is order-insensitive; formatting always uses the scenario's order."""
    items = mode.format().split(",")
    shuffled = ",".join(items[i] for i in order)
    assert Mode.parse(shuffled, S1).format() == mode.format()


@settings(max_examples=60)
@given(mode_st)
def test_successors_differ_in_allowed_range(mode):
    """Every successor differs in 1..max_changes interfaces, satisfies eq. (2), allowed only."""
    for nxt in successors(mode, S1):
        assert 1 <= len(mode.changed(nxt)) <= S1.search.max_changes
        for s in nxt.states:
            assert (s.partner is None) == (s.type is None)
            assert s.free or (s.partner, s.type) in S1.allowed[s.interface]


@settings(max_examples=60)
@given(mode_st, mode_st)
def test_gamma_is_symmetric_for_sticking(a, b):
    """For a sticking-only scenario, b ∈ Γ(a) ⇔ a ∈ Γ(b)."""
    assert (b in successors(a, S1)) == (a in successors(b, S1))


def test_mode_counts():
    """Scenario 1: 2·2·2·2·3 = 48 distinct modes, 36 successors of c_init (≤ 3 changes)."""
    assert len(set(MODES)) == 48
    assert len(successors(initial_mode(S1), S1)) == 36
    assert initial_mode(S1) not in successors(initial_mode(S1), S1)


def test_eq2_is_enforced():
    """A contact state with a partner but no type (or vice versa) violates eq. (2)."""
    with pytest.raises(ModeError, match=r"eq. \(2\)"):
        ContactState("left_hand", "box_left", None)
    with pytest.raises(ModeError, match=r"eq. \(2\)"):
        ContactState("left_hand", None, "stick")


@pytest.mark.parametrize(
    "text,message",
    [
        ("", "empty mode text"),
        ("left_hand=free", "missing interfaces: right_hand"),
        ("left_knee=free", "unknown active interface 'left_knee'; valid: left_hand"),
        ("left_hand=free,left_hand=free", "appears twice"),
        ("left_hand", "expected 'interface=partner:type'"),
        ("left_hand=box_right:stick", "not an allowed contact; valid: free, box_left:stick"),
        ("left_hand=box_left:slide", "not an allowed contact"),
    ],
)
def test_bad_mode_text(text, message):
    """Bad mode text is rejected with a message that lists valid options."""
    with pytest.raises(ModeError, match=message):
        Mode.parse(text, S1)


LIFT = [
    "left_hand=free,right_hand=free,left_foot=floor:stick,right_foot=floor:stick,box_bottom=floor:stick",
    "left_hand=box_left:stick,right_hand=box_right:stick,left_foot=floor:stick,right_foot=floor:stick,box_bottom=floor:stick",
    "left_hand=box_left:stick,right_hand=box_right:stick,left_foot=floor:stick,right_foot=floor:stick,box_bottom=free",
    "left_hand=box_left:stick,right_hand=box_right:stick,left_foot=floor:stick,right_foot=floor:stick,box_bottom=tabletop:stick",
]


def test_prefix_chain_checks():
    """A prefix must start at c_init and follow Γ; the lift-and-place chain is valid."""
    p = Prefix.parse(";".join(LIFT), S1)
    assert p.depth == 3 and is_goal_mode(p.last, S1)
    with pytest.raises(ModeError, match="not the scenario's initial mode"):
        Prefix.parse(";".join(LIFT[1:]), S1)
    with pytest.raises(ModeError, match="not a successor"):
        Prefix.parse(";".join([LIFT[0], LIFT[0]]), S1)


def test_transition_consistency_sets():
    """(9a)/(9b): kept and released contacts keep their relative pose; new ones do not."""
    a, b, c, d = (Mode.parse(t, S1) for t in LIFT)
    assert consistent_interfaces(a, b) == ("left_foot", "right_foot", "box_bottom")
    assert consistent_interfaces(b, c) == (
        "left_hand",
        "right_hand",
        "left_foot",
        "right_foot",
        "box_bottom",
    )
    assert "box_bottom" not in consistent_interfaces(c, d)


def test_describe_reports_graph():
    """describe() reports 48 modes, 5 active interfaces, 12 (standing) goal modes."""
    info = describe(S1)
    assert info["modes"] == 48 and len(info["interfaces"]["active"]) == 5
    assert info["goal_modes"] == 12 and len(info["successors_of_initial"]) == 36
