"""The order in which a node's successors Γ(c_d) are tried (``[search] order``).

Both rules start from one seeded permutation of Γ(c_d) (the run's
``numpy.random.Generator``: a run and its resumption draw the same orders):

- ``random`` (the paper's): the permutation itself.
- ``object``: a cheap prior that needs no solve. The task is the object's, so a
  successor is ranked by what its mode switch does to the object:

  0. it changes how the object is *supported*: the contact state of one of the object's
     own active interfaces (``box_bottom=floor:stick`` → ``free`` or → ``tabletop``);
  1. it changes what *touches* the object: a robot interface whose partner, before or
     after, is one of the object's faces (a palm grasps or lets go);
  2. anything else (the robot's own contacts with the environment: a foot).

  The permutation is sorted by rank (stable), so each group keeps the seeded random
  order. Every successor is still tried; only *when* changes, which is what matters
  under progressive widening (a node holds ⌈k·N^α⌉ children) or a finite budget.

  Measured (widening, seed 0, 2 workers), the prior does not pay, so
  ``random`` stays the default. Scenario 1: 0 validated of 10 TO solves in 250
  expansions (random: 5; the full rule: 10): it fronts the root's switches that free
  the box, most of them one-palm holds or nothing at all holding it, whose subtrees
  fail. Scenario 2: no validated solution after 946 expansions (1904 s; stopped), where
  random found the two-handed throw after 1133: one level down it fronts the goal modes
  (the box onto the 1.6 m table, out of reach) before the flight. The throw's c_1 moved
  from place 33 of the root's 36 to place 20 (seed 0) or 11 (seed 1).

- ``statics``: a prior from the object's statics (``common.statics``), again without a
  solve. Problem (8) is kinematic, so it admits modes that no trajectory can hold for a
  stage: one palm alone on a side of a box that nothing else carries (its friction cone
  is horizontal), or a box that leaves the floor with nothing on it (it was at rest and
  falls into the surface). The successors are ranked

  0. goal modes (the object on its goal surface: a TO solve, or a cheap refusal);
  1. *launches*: a held object (robot contacts, no support) let go of entirely: it flies,
     the one way to put it beyond the robot's reach;
  2. the rest whose object contacts can carry its weight (or that keep it flying);
  3. those whose object contacts cannot: tried late, not dropped (a one-palm shove can
     start a throw);
  4. *refused*: a direct partner switch that no configuration satisfies
     (``common.contact_rules.impossible_switches``: the box bottom from the floor straight
     onto the tabletop), a necessary condition of (8) that the kinematic worker decides
     without a solve. Tried last, not dropped: Γ is the paper's. Fronting them (as goal
     modes) opens each box-on-the-floor node with a run of certain
     refusals, each backing up the infeasible cost: in a 250-expansion scenario-1 run
     (stance, goal-only at the limit, seed 0) 135 of the 250 expansions were such refusals.

- ``stance``: the ``statics`` groups, and within each group the switches that keep the
  robot's stance (no foot made or broken) before those that change it. A switch of the
  feet moves the support polygon: the robot must first carry its centre of mass over the
  foot that stays, which problem (8) does not model, so the task's own switches (grasp,
  lift, let go, place) come first and a step is tried after them, not dropped.

One step above the depth limit (``[search] goal_only_at_limit = true``) a node tries
only its goal-mode successors: a child at the limit ends the prefix, and a prefix whose
last mode is not a goal mode can never be completed (in a 2000-expansion scenario-2 run
with widening, 1137 of the 1163 feasible depth-3 nodes were such dead ends). No
goal-reaching prefix is lost, but it is not the default (``false``, the paper's rule:
all of Γ): measured on scenario 2 (widening, seed 0) every depth-3
expansion then became a goal attempt, 67 of the first 69 kinematically infeasible at
~12 s each (two full joint solves to the iteration cap), against cheap dead ends that
the incremental solve certifies in ~0.1 s and whose J_kin guides the search; the run
made 139 expansions in 635 s and was stopped. On scenario 1 it pays: there the goal
attempts under a carried box are mostly feasible, and the refused ones (direct switches
from the floor) cost no solve. With widening and ``stance`` on scenario 1
(250 expansions, seeds 0 and 1) it is the best rule measured, 62 and 58
validated solutions (README); ``locoman run --goal-only-at-limit`` turns it on per run.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from locoman.common.contact_rules import impossible_switches
from locoman.common.modes import Mode, Prefix, is_goal_mode
from locoman.common.roles import object_contacts, roles
from locoman.common.scenario import Scenario
from locoman.common.statics import holds_weight

SUPPORT, TOUCH, OTHER = 0, 1, 2
GOAL, LAUNCH, HELD, UNHELD, REFUSED = 0, 1, 2, 3, 4


def rank(mode: Mode, successor: Mode, scenario: Scenario) -> int:
    """The ``object`` prior's group of the switch ``mode`` → ``successor`` (0 first)."""
    objects = roles(scenario).objects  # the object's interfaces (cached per scenario)
    changed = mode.changed(successor)
    if any(name in objects for name in changed):
        return SUPPORT
    for name in changed:
        if mode[name].partner in objects or successor[name].partner in objects:
            return TOUCH
    return OTHER


def statics_rank(mode: Mode, successor: Mode, scenario: Scenario) -> int:
    """The ``statics`` prior's group of the switch ``mode`` → ``successor`` (0 first):
    GOAL, then LAUNCH (a held object let go: it flies), HELD (the object's contacts can
    carry its weight, or it keeps flying), UNHELD (they cannot, ``common.statics``),
    REFUSED (a direct switch no configuration satisfies, ``impossible_switches``)."""
    if impossible_switches(scenario, Prefix((mode, successor))):
        return REFUSED
    if is_goal_mode(successor, scenario):
        return GOAL
    if not object_contacts(successor, scenario).faces:  # the object touches nothing: it flies
        before = object_contacts(mode, scenario)
        if not before.faces:
            return HELD  # it was flying already
        # let go from a rest on a surface it falls; let go by the robot it moves on
        return UNHELD if before.rests else LAUNCH
    return HELD if holds_weight(successor, scenario) else UNHELD


def changes_stance(mode: Mode, successor: Mode, scenario: Scenario) -> bool:
    """Whether the switch ``mode`` → ``successor`` makes or breaks a foot's contact."""
    feet = roles(scenario).feet
    return any(name in feet for name in mode.changed(successor))


def stance_rank(mode: Mode, successor: Mode, scenario: Scenario) -> tuple[int, bool]:
    """The ``stance`` prior's key: the ``statics`` group, then whether the feet change."""
    return statics_rank(mode, successor, scenario), changes_stance(mode, successor, scenario)


def draw_order(
    rng: np.random.Generator,
    mode: Mode,
    successors: Sequence[Mode],
    scenario: Scenario,
    goal_only: bool = False,
) -> list[int]:
    """Indices into ``successors`` in the order they are tried, by ``[search] order``;
    ``goal_only``: only the goal modes among them (the node's children would be at the
    depth limit, where a non-goal mode is a dead end). The permutation is drawn in full
    either way, so the run's random stream does not depend on the filter."""
    rule = scenario.search.order if scenario.search is not None else "random"
    order = [int(i) for i in rng.permutation(len(successors))]
    if goal_only:
        order = [i for i in order if is_goal_mode(successors[i], scenario)]
    if rule == "object":
        order.sort(key=lambda i: rank(mode, successors[i], scenario))
    elif rule == "statics":
        order.sort(key=lambda i: statics_rank(mode, successors[i], scenario))
    elif rule == "stance":
        order.sort(key=lambda i: stance_rank(mode, successors[i], scenario))
    return order
