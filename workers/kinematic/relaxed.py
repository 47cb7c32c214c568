"""A necessary condition of problem (8) from its last configuration alone.

The joint solve of (8) for a depth-D prefix moves q_1..q_D together; when no joint
solution exists it is the most expensive verdict the search pays for (three attempts
of the interpreted depth-D NLP). Many such prefixes fail at q_D alone: the box on the
1.6 m tabletop while a palm still touches it and both feet stand where they stood at
q_0 is out of the G1's reach, whatever q_1..q_{D-1} do. ``relaxation`` keeps only
constraints on q_D that every solution of (8) satisfies:

- **anchored contacts**: an interface that sticks to the same partner in every mode
  c_0..c_{D-1} keeps its pose relative to that partner from q_0 to q_D (9a/9b chained
  over the transitions): so q_D must satisfy (9a/9b) against q_0 = x_init for it;
- **contacts at q_D**: every contact of c_D holds at q_D, and so does every contact of
  c_{D-1} that c_D releases (its relative pose is kept from q_{D-1}, where the contact
  held, so the contact rows, inside the shrunk patch, normals opposed, hold at q_D);
- **collision** at q_D with the exemptions of the transition c_{D-1} → c_D, and the
  joint limits.

That is the depth-1 NLP (compiled) with x_init as q_0 and the synthetic modes
(anchored c_0*, touching c_D*). Dropped: everything that ties q_D to q_1..q_{D-1}
beyond the anchors. ``solve.solve_prefix`` refuses a prefix whose relaxation IPOPT
solves from none of its seeds, without the joint solve. Like every verdict of (8) this rests on
a local solver: ``locoman audit`` measures the false negatives, and the relaxation was
checked against the joint solves' verdicts on whole search trees before it was used.
"""

from __future__ import annotations

from locoman.common.contact_rules import touching
from locoman.common.modes import ContactState, Mode, Prefix
from locoman.common.scenario import Scenario
from locoman.workers.kinematic.problem import Config, KinematicProblem, assemble, get_nlp
from locoman.workers.kinematic.problem import initial_configuration as x_init


def anchored_mode(prefix: Prefix) -> Mode:
    """c_0*: c_0's contact for an interface that sticks to one partner in all of
    c_0..c_{D-1}, free for every other interface."""
    head = prefix.modes[:-1]
    states = []
    for s in prefix.modes[0].states:
        kept = not s.free and s.type == "stick" and all(m[s.interface] == s for m in head)
        states.append(s if kept else ContactState(s.interface))
    return Mode(tuple(states))


def touching_mode(prefix: Prefix) -> Mode:
    """c_D*: c_D's contact, or the contact c_{D-1} releases into q_D, or free."""
    prev, last = prefix.modes[-2], prefix.modes[-1]
    return Mode(tuple(s if not s.free else prev[s.interface] for s in last.states))


def relaxation(scenario: Scenario, prefix: Prefix, seed: Config) -> KinematicProblem:
    """The last-configuration relaxation of (8) for ``prefix`` (depth ≥ 2), q_D from ``seed``."""
    if prefix.depth < 2:
        raise ValueError(f"the relaxation needs a prefix of depth >= 2, got {prefix.depth}")
    modes = (anchored_mode(prefix), touching_mode(prefix))
    touch = touching(prefix.modes[-2], prefix.modes[-1])
    refs = [(seed[0].copy(), seed[1].copy())]
    return assemble(
        scenario,
        prefix,
        modes,
        [x_init(scenario)],
        refs,
        warm=True,
        nlp=get_nlp(scenario, 1),
        touch=[touch],
    )
