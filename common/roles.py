"""Who is who in a scenario, and what touches its object in a mode.

Roles come from the scenario's interfaces and allowed contacts, not from names: a
**hand** is an active robot interface with an allowed partner on the object (a box
face); a **foot** is an active robot interface whose allowed partners are all
environment surfaces; a **support** contact joins an object interface and an
environment surface (``box_bottom=floor:stick``). Shared by the behaviour families,
the statics rule, the successor order and the re-check of problem (8).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

from locoman.common.modes import Mode
from locoman.common.scenario import Scenario

#: Bodies of the environment: a contact of the object with one of them supports it.
SURFACES = ("floor", "table")


@dataclass(frozen=True)
class Roles:
    """The scenario's interfaces by role: hands, feet, object interfaces, surfaces."""

    hands: tuple[str, ...]
    feet: tuple[str, ...]
    objects: frozenset[str]
    surfaces: frozenset[str]


@lru_cache(maxsize=32)
def roles(scenario: Scenario) -> Roles:
    """Hands and feet (active robot interfaces, by allowed partners) and the bodies."""
    body = {i.name: i.body for i in scenario.interfaces}
    objects = frozenset(n for n, b in body.items() if b == "object")
    surfaces = frozenset(n for n, b in body.items() if b in SURFACES)
    hands, feet = [], []
    for name in scenario.active:
        partners = {p for p, _ in scenario.allowed.get(name, ())}
        if body[name] != "robot" or not partners:
            continue
        if partners & objects:
            hands.append(name)
        elif partners <= surfaces:
            feet.append(name)
    return Roles(tuple(hands), tuple(feet), objects, surfaces)


@dataclass(frozen=True)
class ObjectContacts:
    """The object's contacts in one mode."""

    #: (object face interface, the interface on the other side) of every contact
    faces: tuple[tuple[str, str], ...]
    #: how many of them are supports (the object on an environment surface)
    supports: int
    #: whether one support contact sticks (the object is at rest on a static surface)
    stuck: bool
    #: how many are robot interfaces on an object face
    robot: int

    @property
    def rests(self) -> bool:
        """At rest on a support: it sticks to one, or lies on one with no robot on it."""
        return self.supports > 0 and (self.stuck or self.robot == 0)


def object_contacts(mode: Mode, scenario: Scenario) -> ObjectContacts:
    """What touches the object in ``mode``, from either side of each contact."""
    r = roles(scenario)
    faces, supports, stuck, robot = [], 0, False, 0
    for s in mode.states:
        if s.free:
            continue
        if s.interface in r.objects:  # the object's own interface in contact
            faces.append((s.interface, s.partner))
            if s.partner in r.surfaces:
                supports += 1
                stuck = stuck or s.type == "stick"
            else:
                robot += 1
        elif s.partner in r.objects:  # a robot interface on an object face
            faces.append((s.partner, s.interface))
            robot += 1
    return ObjectContacts(tuple(faces), supports, stuck, robot)
