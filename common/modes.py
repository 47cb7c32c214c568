"""Contact states (eq. 1-2), modes (eq. 3), prefixes (eq. 11) and the successor map Γ.

Text form (CLI, DB, logs), in the scenario's active-interface order::

    left_hand=box_left:stick,right_hand=free,left_foot=floor:stick,...

A sequence (a prefix) joins modes with ``;``.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

from locoman.common.errors import LocomanError, ModeError
from locoman.common.scenario import CONTACT_TYPES, Scenario

FREE = "free"


@dataclass(frozen=True, order=True)
class ContactState:
    """m_i = (i, j_i, θ_i) of eq. (1); ``partner is None`` ⇔ ``type is None`` (eq. 2) ⇔ free."""

    interface: str
    partner: str | None = None
    type: str | None = None

    def __post_init__(self) -> None:
        if (self.partner is None) != (self.type is None):
            raise ModeError(
                f"{self.interface}: eq. (2) requires partner and type to be both set or both "
                f"free, got partner={self.partner!r} type={self.type!r}"
            )
        if self.type is not None and self.type not in CONTACT_TYPES:
            raise ModeError(
                f"{self.interface}: unknown contact type {self.type!r}; valid: "
                + ", ".join(CONTACT_TYPES)
            )

    @property
    def free(self) -> bool:
        return self.partner is None

    def format(self) -> str:
        return f"{self.interface}={FREE if self.free else f'{self.partner}:{self.type}'}"


@dataclass(frozen=True, order=True)
class Mode:
    """A contact mode c (eq. 3): one contact state per active interface, in scenario order."""

    states: tuple[ContactState, ...]

    def __getitem__(self, interface: str) -> ContactState:
        for s in self.states:
            if s.interface == interface:
                return s
        raise ModeError(
            f"unknown interface {interface!r}; valid: "
            + ", ".join(s.interface for s in self.states)
        )

    @property
    def interfaces(self) -> tuple[str, ...]:
        return tuple(s.interface for s in self.states)

    def format(self) -> str:
        return ",".join(s.format() for s in self.states)

    def __str__(self) -> str:
        return self.format()

    def changed(self, other: Mode) -> tuple[str, ...]:
        """Interfaces whose contact state differs between ``self`` and ``other``."""
        return tuple(a.interface for a, b in zip(self.states, other.states, strict=True) if a != b)

    @classmethod
    def parse(cls, text: str, scenario: Scenario) -> Mode:
        """Parse the text form; rejects unknown interfaces, disallowed partners, eq. (2)."""
        if not isinstance(text, str) or not text.strip():
            raise ModeError("empty mode text; expected 'interface=partner:type|free,...'")
        given: dict[str, ContactState] = {}
        for item in text.strip().split(","):
            name, sep, value = item.strip().partition("=")
            if not sep:
                raise ModeError(
                    f"{item.strip()!r}: expected 'interface=partner:type' or 'interface=free'"
                )
            if name not in scenario.active:
                raise ModeError(
                    f"unknown active interface {name!r}; valid: " + ", ".join(scenario.active)
                )
            if name in given:
                raise ModeError(f"interface {name!r} appears twice")
            given[name] = _parse_state(name, value.strip(), scenario)
        missing = [n for n in scenario.active if n not in given]
        if missing:
            raise ModeError("mode is missing interfaces: " + ", ".join(missing))
        return cls(tuple(given[n] for n in scenario.active))


def _parse_state(name: str, value: str, scenario: Scenario) -> ContactState:
    if value == FREE:
        return ContactState(name)
    partner, sep, ctype = value.partition(":")
    if not sep or not partner or not ctype:
        raise ModeError(f"{name}={value}: expected 'partner:type' or 'free' (eq. 2)")
    options = scenario.allowed[name]
    if (partner, ctype) not in options:
        valid = ", ".join(f"{p}:{t}" for p, t in options) or "none"
        raise ModeError(f"{name}={value}: not an allowed contact; valid: free, {valid}")
    return ContactState(name, partner, ctype)


@dataclass(frozen=True)
class Prefix:
    """A tree node s_d = (c_0, ..., c_d) of eq. (11); ``depth`` is d."""

    modes: tuple[Mode, ...]

    def __post_init__(self) -> None:
        if not self.modes:
            raise ModeError("a prefix holds at least the initial mode")

    @property
    def depth(self) -> int:
        return len(self.modes) - 1

    @property
    def last(self) -> Mode:
        return self.modes[-1]

    def extend(self, mode: Mode) -> Prefix:
        """s_{d+1} of eq. (12)."""
        return Prefix((*self.modes, mode))

    def format(self) -> str:
        return ";".join(m.format() for m in self.modes)

    def __str__(self) -> str:
        return self.format()

    @classmethod
    def parse(cls, text: str, scenario: Scenario, check_chain: bool = True) -> Prefix:
        """Parse ``M0;M1;...``; with ``check_chain`` it must start at c_init and follow Γ."""
        parts = [p for p in text.split(";") if p.strip()] if isinstance(text, str) else []
        if not parts:
            raise ModeError("empty sequence; expected 'M0;M1;...' in mode text form")
        modes = []
        for k, part in enumerate(parts):
            try:
                modes.append(Mode.parse(part, scenario))
            except ModeError as exc:
                raise ModeError(f"mode {k}: {exc}") from None
        prefix = cls(tuple(modes))
        if check_chain:
            check_sequence(prefix, scenario)
        return prefix


@lru_cache(maxsize=32)
def initial_mode(scenario: Scenario) -> Mode:
    """c_init, parsed from the scenario's ``initial.mode`` text form."""
    return Mode.parse(scenario.initial_mode_text, scenario)


def check_sequence(prefix: Prefix, scenario: Scenario) -> None:
    """Raise unless the prefix starts at c_init and each c_{k+1} ∈ Γ(c_k)."""
    if prefix.modes[0] != initial_mode(scenario):
        raise ModeError(
            f"mode 0 is not the scenario's initial mode {initial_mode(scenario).format()!r}"
        )
    limit = scenario.search.max_changes
    for k, (a, b) in enumerate(itertools.pairwise(prefix.modes)):
        n = len(a.changed(b))
        if not 1 <= n <= limit:
            raise ModeError(
                f"mode {k + 1} is not a successor of mode {k}: {n} interfaces "
                f"change, Γ allows 1..{limit}"
            )


@lru_cache(maxsize=32)
def all_modes(scenario: Scenario) -> tuple[Mode, ...]:
    """Every mode of C: the product of each active interface's free + allowed states."""
    choices = [
        [ContactState(n)] + [ContactState(n, p, t) for p, t in scenario.allowed[n]]
        for n in scenario.active
    ]
    return tuple(Mode(tuple(combo)) for combo in itertools.product(*choices))


def successors(mode: Mode, scenario: Scenario) -> tuple[Mode, ...]:
    """Γ(c): modes differing from c in 1..max_changes interfaces (allowed contacts only)."""
    limit = scenario.search.max_changes
    return tuple(m for m in all_modes(scenario) if 1 <= len(mode.changed(m)) <= limit)


def is_goal_mode(mode: Mode, scenario: Scenario) -> bool:
    """The discrete goal: the goal interface (``box_bottom``) on the goal partner, and the
    robot supported: at least one of ``goal.support`` (the feet) in contact."""
    goal = scenario.goal
    return mode[goal.interface].partner == goal.partner and any(
        not mode[name].free for name in goal.support
    )


#: Largest J_kin (goal distance at q_d over the one at q_0) of a box that problem (8)
#: brought to X_goal at q_d: its goal pull is a cost (w_goal), so a pushed box stops a
#: few per cent of the way short (measured 2-5 % on ``table_push``); problem (10)'s
#: X_goal constraint closes the rest or the TO fails.
GOAL_REACHED = 0.1


def goal_may_slide(scenario: Scenario) -> bool:
    """Whether the goal interface may slide on the goal partner (``slide`` in its Θ)."""
    goal = scenario.goal
    return (goal.partner, "slide") in scenario.allowed.get(goal.interface, ())


def reaches_goal(prefix: Prefix, j_kin: float, scenario: Scenario) -> bool:
    """Whether a feasible ``prefix`` is a goal node (terminal, its TO queued): its last
    mode is a goal mode, the goal interface does not slide in its last stage c_{d−1},
    and, where the box may slide on the goal surface, problem (8) brought it to X_goal
    at q_d (J_kin ≤ ``GOAL_REACHED``).

    A box that slides in the last stage cannot be set down at rest at the last knot:
    Coulomb friction vanishes as its slip does (``common.sliding``), so a push ends with
    a stage in which the box sticks. And a box that may slide on the tabletop can be on
    it without being placed: a push starts with the box on the near edge. Such prefixes
    stay open so that their children can slide the box on and stop it. Where the goal
    contact only sticks, the goal mode alone decides (the box placed is where problem
    (10) puts it).
    """
    last, goal = prefix.last, scenario.goal
    if not is_goal_mode(last, scenario):
        return False
    if prefix.depth >= 1 and prefix.modes[-2][goal.interface].type == "slide":
        return False
    return not goal_may_slide(scenario) or j_kin <= GOAL_REACHED


def consistent_interfaces(a: Mode, b: Mode) -> tuple[str, ...]:
    """Interfaces k whose relative pose must be kept from c_i=a to c_{i+1}=b.

    (9a) a kept contact and (9b) a released one; a partner switch counts as a release
    plus a make, so the old contact also holds at the transition
    configuration q_{i+1}. Hence: every interface in contact in ``a``.
    """
    return tuple(s.interface for s in a.states if not s.free)


def changes(prev: Mode | None, mode: Mode) -> tuple[str, ...]:
    """What changed from ``prev`` into ``mode``, one short label per interface:
    ``left_hand→box_left`` (a contact made or switched; ``box_left:slide`` when it
    slides), ``box_bottom→free`` (released); ``("start",)`` for the first mode and
    ``("unchanged",)`` when nothing did."""
    if prev is None:
        return ("start",)
    out = []
    for name in prev.changed(mode):
        st = mode[name]
        target = FREE if st.free else st.partner + (":slide" if st.type == "slide" else "")
        out.append(f"{name}→{target}")
    return tuple(out) or ("unchanged",)


def sequence_label(modes: Sequence[str], scenario: Scenario | None) -> str:
    """A mode sequence in short form, ``c1 left_hand→box_left, right_hand→box_right ·
    c2 box_bottom→tabletop`` (c_0 is c_init); the raw texts joined by `` ; `` when
    ``scenario`` is None or a mode does not parse against it."""
    if scenario is None:
        return " ; ".join(modes)
    try:
        parsed = [Mode.parse(m, scenario) for m in modes]
    except LocomanError:
        return " ; ".join(modes)
    labels = (
        f"c{k} " + ", ".join(changes(parsed[k - 1], parsed[k])) for k in range(1, len(parsed))
    )
    return " · ".join(labels)


def describe(scenario: Scenario) -> dict:
    """The mode graph at a glance: what ``locoman scenario show --json`` prints."""
    modes = all_modes(scenario)
    init = initial_mode(scenario)
    return {
        "name": scenario.name,
        "description": scenario.description,
        "source": scenario.source,
        "interfaces": {"active": list(scenario.active), "passive": list(scenario.passive)},
        "modes": len(modes),
        "initial_mode": init.format(),
        "successors_of_initial": [m.format() for m in successors(init, scenario)],
        "goal_modes": sum(is_goal_mode(m, scenario) for m in modes),
        "max_changes": scenario.search.max_changes,
        "depth": scenario.search.depth,
        "iterations": scenario.search.iterations,
        "table_top": scenario.table.top,
    }
