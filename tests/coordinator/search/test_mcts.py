"""MCTS over prefixes (eq. 11-17), in memory: no database, no store module."""

from __future__ import annotations

import itertools
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from locoman.common.errors import ScenarioError
from locoman.common.modes import Prefix, all_modes, initial_mode, is_goal_mode, successors
from locoman.common.results import INFEASIBLE_COST, KinematicResult
from locoman.common.scenario_files import parse_scenario
from locoman.common.statuses import NodeStatus
from locoman.coordinator.search.mcts import Search
from tests.coordinator.fakes import kin_result
from tests.paper import paper_scenario, paper_text

S1 = paper_scenario("scenario1")
ROOT = Path(__file__).resolve().parents[3]


def _search(iterations=50, depth=3, seed=0) -> Search:
    search = Search(S1, budget=iterations, depth_limit=depth, beta=S1.search.beta, seed=seed)
    ids = itertools.count(1)
    search.index(search.start(), next(ids))
    search.ids = ids  # the "store" of these tests: ids in creation order
    return search


def _complete(search: Search, expand, result: KinematicResult | None = None):
    rec = search.record_kin(
        expand.parent, expand.prefix, result or kin_result(expand.prefix.format())
    )
    search.index(rec.node, next(search.ids))
    if rec.queue_to:
        search.record_to(rec.node, 0.01)
    return rec


def _drive(search: Search, parallel: int = 1, rng=None) -> None:
    pending = []
    while True:
        while len(pending) < parallel and (e := search.choose()) is not None:
            pending.append(e)
        if not pending:
            return
        _complete(search, pending.pop(int(rng.integers(len(pending))) if rng is not None else 0))


def _tree(search: Search) -> list[tuple]:
    out = []
    for node in sorted(search.nodes.values(), key=lambda n: n.id):
        out.append((node.prefix.format(), node.status, node.visits, round(node.cost_sum, 9)))
    return out


def test_select_extends_the_parent_prefix_by_a_successor():
    """An expansion's prefix is the parent's prefix plus one mode of Γ(c_d)."""
    search = _search()
    expand = search.choose()
    assert expand.parent is search.root
    assert expand.prefix.modes[:-1] == search.root.prefix.modes
    assert expand.prefix.last in successors(initial_mode(S1), S1)
    assert isinstance(expand.prefix, Prefix) and search.root.in_flight == 1


def test_selection_follows_eq17():
    """Once the root is fully expanded the next expansion descends into argmin of eq. (17)."""
    search = _search(iterations=500, depth=2)
    for _ in range(len(successors(search.root.mode, S1))):
        _complete(search, search.choose())
    root = search.root
    feasible = [c for c in root.children if c.status == NodeStatus.FEASIBLE]

    def eq17(c):
        return c.cost_sum / c.visits - search.beta * math.sqrt(
            math.log(root.visits) / (c.visits + 1)
        )

    best = min(feasible, key=lambda c: (eq17(c), c.id))
    assert search.choose().parent is best


def test_virtual_loss_spreads_parallel_selections():
    """With tied children, W selections in flight go to W different subtrees."""
    search = _search(iterations=500, depth=2)
    for _ in range(len(successors(search.root.mode, S1))):
        _complete(search, search.choose())
    for c in search.root.children:  # tie every child's mean cost
        c.cost_sum = 0.5 * c.visits
    parents = [search.choose().parent.id for _ in range(4)]
    assert len(set(parents)) == 4
    assert search.root.in_flight == 4


def test_exhaustion_ends_the_run_early():
    """Depth 1: after |Γ(c_init)| expansions the root is exhausted and the run says so."""
    search = _search(iterations=1000, depth=1)
    _drive(search)
    assert search.exhausted and search.finished
    assert search.iterations == len(successors(search.root.mode, S1))
    assert search.choose() is None
    status, reason = search.end_reason()
    assert status == "exhausted" and "exhausted" in reason


def test_same_seed_same_tree():
    """The expansion order is drawn from the seeded generator: same seed, same tree."""
    trees = []
    for seed in (7, 7, 8):
        search = _search(iterations=60, depth=3, seed=seed)
        _drive(search)
        trees.append(_tree(search))
    assert trees[0] == trees[1]
    assert trees[0] != trees[2]


def test_visit_invariants_with_parallel_out_of_order_results():
    """Root visits = completed iterations; a node's visits ≥ the sum of its children's."""
    search = _search(iterations=120, depth=3)
    _drive(search, parallel=3, rng=np.random.default_rng(1))
    assert search.finished and search.iterations == 120
    assert search.root.visits == 120
    for node in search.nodes.values():
        assert node.visits >= sum(c.visits for c in node.children)


def test_infeasible_child_backpropagates_the_penalty():
    """An infeasible child adds one visit of cost 1.0 along the path (no progress)."""
    search = _search(iterations=10)
    expand = search.choose()
    rec = search.record_kin(expand.parent, expand.prefix, KinematicResult(False, float("nan"), ()))
    assert rec.node.status == NodeStatus.INFEASIBLE and rec.node.exhausted
    assert rec.path == [search.root] and rec.cost == INFEASIBLE_COST and rec.visits == 1
    assert search.root.visits == 1 and search.root.cost_sum == INFEASIBLE_COST


def test_to_correction_adds_cost_not_visits():
    """A goal-reaching child asks for a TO job; its J_TO is added to cost_sum only."""
    search = _search(iterations=10)
    expand = search.choose()
    goal = next(m for m in all_modes(S1) if is_goal_mode(m, S1))
    rec = search.record_kin(
        expand.parent, search.root.prefix.extend(goal), KinematicResult(True, 0.0, ())
    )
    child = rec.node
    assert rec.queue_to and child.goal and child.terminal and search.to_pending == 1
    visits, cost = search.root.visits, search.root.cost_sum
    to = search.record_to(child, 0.25)
    assert to.visits == 0 and to.path == [search.root, child]
    assert search.root.visits == visits and math.isclose(search.root.cost_sum, cost + 0.25)
    assert child.j_to == 0.25 and search.to_pending == 0


def test_failed_expansion_spends_budget_without_a_visit():
    """A kin job failed for good: a failed child, no visit, one unit of budget spent."""
    search = _search(iterations=3)
    expand = search.choose()
    rec = search.record_kin_failed(expand.parent, expand.prefix, "boom")
    assert rec.node.status == NodeStatus.FAILED and rec.node.reason == "boom"
    assert search.root.visits == 0 and search.failed == 1 and search.budget_left == 2


def test_the_tree_runs_without_sqlalchemy():
    """The tree module and these tests import neither SQLAlchemy nor a store module."""
    code = (
        "import sys, tests.coordinator.search.test_mcts as t; t.test_same_seed_same_tree(); "
        "bad = [m for m in sys.modules if m.startswith('sqlalchemy') or m in "
        "('locoman.coordinator.store', 'locoman.coordinator.store.db', "
        "'locoman.coordinator.store.schema', 'locoman.coordinator.owners.run')]; "
        "assert not bad, bad"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


def test_in_flight_cap_holds_selections_until_a_result():
    """With ``max_in_flight`` = 3 a fourth selection finds nothing while three are in
    flight, and one recorded result lets the next start; the automatic cap is an eighth
    of the budget, at least 4."""
    search = Search(S1, budget=500, depth_limit=3, beta=S1.search.beta, seed=0, max_in_flight=3)
    ids = itertools.count(1)
    search.index(search.start(), next(ids))
    search.ids = ids
    flying = [search.choose() for _ in range(3)]
    assert all(flying) and search.choose() is None
    changes = search.changes
    _complete(search, flying[0])
    assert search.changes > changes
    assert search.choose() is not None and search.in_flight == 3
    assert _search(iterations=250).in_flight_cap == 32
    assert _search(iterations=10).in_flight_cap == 4


def test_max_in_flight_is_read_and_checked_at_the_door():
    """``[search] max_in_flight`` sets the cap; a negative or fractional one is refused
    in one line naming the field."""
    text = paper_text("scenario1")
    read = parse_scenario(text.replace("[search]", "[search]\nmax_in_flight = 16"), source="s")
    assert Search(read, 250, 3, 1.0, 0).in_flight_cap == 16
    for bad, message in (("-1", "must be >= 0"), ("2.5", "must be an integer")):
        with pytest.raises(ScenarioError) as err:
            parse_scenario(text.replace("[search]", f"[search]\nmax_in_flight = {bad}"), "bad")
        line = str(err.value)
        assert "search.max_in_flight" in line and message in line and "\n" not in line


def test_a_box_that_may_slide_is_placed_only_in_x_goal():
    """In a scene whose box may slide on the tabletop (table_push), a goal-mode child
    whose box problem (8) left outside X_goal stays open (no TO, expandable); in X_goal
    it is a goal node. Scenario 1 (stick only) queues the TO either way."""
    from locoman.common.scenario_files import load_scenario

    push = load_scenario("table_push")
    for scenario, j_kin, goal in ((push, 0.5, False), (push, 0.0, True), (S1, 0.5, True)):
        search = Search(scenario, budget=10, depth_limit=3, beta=1.4, seed=0)
        search.index(search.start(), 1)
        expand = search.choose()
        mode = next(
            m for m in successors(initial_mode(scenario), scenario) if is_goal_mode(m, scenario)
        )
        rec = search.record_kin(
            expand.parent, search.root.prefix.extend(mode), KinematicResult(True, j_kin, ())
        )
        assert rec.queue_to is goal and rec.node.goal is goal and rec.node.terminal is goal
        assert (search.to_pending == 1) is goal


def test_a_box_sliding_in_the_last_stage_is_not_yet_placed():
    """A prefix whose last stage slides the box is no goal node even in X_goal (its
    friction vanishes as it stops); the push that then sticks the box is one."""
    from locoman.common.modes import reaches_goal
    from locoman.common.scenario_files import load_scenario

    push = load_scenario("table_push")
    start = initial_mode(push).format()
    slide = start.replace("left_hand=free", "left_hand=box_back:stick").replace(
        "right_hand=free", "right_hand=box_back:stick"
    )
    slide = slide.replace("box_bottom=tabletop:stick", "box_bottom=tabletop:slide")
    stick = slide.replace("box_bottom=tabletop:slide", "box_bottom=tabletop:stick")
    released = stick.replace("left_hand=box_back:stick", "left_hand=free")
    assert not reaches_goal(Prefix.parse(f"{start};{slide};{stick}", push), 0.0, push)
    assert reaches_goal(Prefix.parse(f"{start};{slide};{stick};{released}", push), 0.0, push)
    assert not reaches_goal(Prefix.parse(f"{start};{slide};{stick};{released}", push), 0.5, push)
