"""common.statics: the force-balance test of an object's contacts in a mode."""

from __future__ import annotations

import dataclasses

import pytest

from locoman.common.modes import Mode, Prefix, initial_mode
from locoman.common.roles import ObjectContacts, object_contacts
from locoman.common.scenario_files import load_scenario
from locoman.common.statics import holds_weight, unheld_modes

S1 = load_scenario("scenario1")
C0 = initial_mode(S1)


def _mode(scenario=S1, **changes: str) -> Mode:
    text = initial_mode(scenario).format()
    for name, state in changes.items():
        old = next(p for p in text.split(",") if p.startswith(name + "="))
        text = text.replace(old, f"{name}={state}")
    return Mode.parse(text, scenario)


def _with_friction(mu: float):
    faces = tuple(
        dataclasses.replace(i, friction=mu) if i.name in ("box_left", "box_right") else i
        for i in S1.interfaces
    )
    return dataclasses.replace(S1, interfaces=faces)


def test_a_box_on_the_floor_or_between_two_palms_holds_its_weight():
    """The floor pushes the bottom up; two opposite palms rub it up (μ = 0.8)."""
    assert holds_weight(C0, S1)
    lift = _mode(left_hand="box_left:stick", right_hand="box_right:stick", box_bottom="free")
    assert holds_weight(lift, S1)
    on_floor_touched = _mode(left_hand="box_left:stick")
    assert holds_weight(on_floor_touched, S1)


@pytest.mark.parametrize("hand,face", [("left_hand", "box_left"), ("right_hand", "box_right")])
def test_one_palm_on_a_side_cannot_hold_a_free_box(hand, face):
    """A side palm's friction cone is horizontal: it cannot push straight up alone."""
    one = _mode(**{hand: f"{face}:stick", "box_bottom": "free"})
    assert object_contacts(one, S1) == ObjectContacts(((face, hand),), 0, False, 1)
    assert not holds_weight(one, S1)


def test_a_box_that_touches_nothing_holds_nothing():
    """No contact, no force: a free box with no palm on it is not held."""
    flying = _mode(box_bottom="free")
    assert object_contacts(flying, S1) == ObjectContacts((), 0, False, 0)
    assert not holds_weight(flying, S1)


@pytest.mark.parametrize("mu", [0.05, 0.8, 3.0])
def test_the_squeeze_scales_so_any_friction_lets_two_palms_hold(mu):
    """Cones are scale-free: two opposite palms hold for any μ > 0, one palm for none."""
    sc = _with_friction(mu)
    two = _mode(sc, left_hand="box_left:stick", right_hand="box_right:stick", box_bottom="free")
    one = _mode(sc, left_hand="box_left:stick", box_bottom="free")
    assert holds_weight(two, sc) and not holds_weight(one, sc)


def _prefix(*modes: Mode) -> Prefix:
    return Prefix.parse(";".join(m.format() for m in modes), S1)


def test_unheld_modes_name_the_one_palm_hold_and_the_fall_from_rest():
    """A one-palm hold of a free box and a box let go from the floor are named by their
    index; the two-palm lift, the throw from it and the placement are not."""
    lift = _mode(left_hand="box_left:stick", right_hand="box_right:stick", box_bottom="free")
    fly = _mode(box_bottom="free")
    place = _mode(box_bottom="tabletop:stick")
    one = _mode(left_hand="box_left:stick", box_bottom="free")
    assert unheld_modes(S1, _prefix(C0, lift, fly, place)) == []
    assert unheld_modes(S1, _prefix(C0, lift, place)) == []
    assert unheld_modes(S1, _prefix(C0, lift, one, place)) == [
        "c_2: left_hand alone cannot carry the box's weight (friction cones)"
    ]
    assert unheld_modes(S1, _prefix(C0, fly, place)) == [
        "c_1: the box leaves its support at rest with nothing on it (it falls)"
    ]
    pressed = _mode(left_hand="box_left:stick")  # a palm on the box sticking to the floor
    assert unheld_modes(S1, _prefix(C0, pressed, fly))[0].startswith("c_2: the box leaves")


def test_object_contacts_count_supports_robots_and_rest():
    """The box on the floor rests; pressed by a palm while sticking it still rests (at
    rest at the switch); lifted by two palms it has two robot contacts and no support."""
    on_floor = object_contacts(C0, S1)
    assert on_floor == ObjectContacts((("box_bottom", "floor"),), 1, True, 0) and on_floor.rests
    pressed = object_contacts(_mode(left_hand="box_left:stick"), S1)
    assert pressed.supports == 1 and pressed.robot == 1 and pressed.rests
    lift = _mode(left_hand="box_left:stick", right_hand="box_right:stick", box_bottom="free")
    held = object_contacts(lift, S1)
    assert (held.supports, held.robot, held.rests) == (0, 2, False)
