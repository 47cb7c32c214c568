"""Progressive widening: the children bound, depth sooner, the settings."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from locoman.common.errors import ScenarioError
from locoman.common.modes import successors
from locoman.common.results import KinematicResult
from locoman.common.scenario import SearchSettings
from locoman.common.scenario_files import parse_scenario
from locoman.common.statuses import NodeStatus
from locoman.coordinator.search.mcts import Search
from locoman.coordinator.search.widening import Widening
from tests.coordinator.fakes import kin_result
from tests.paper import paper_scenario, paper_text

S1 = paper_scenario("scenario1")
TEXT = paper_text("scenario1")
RULE = Widening(k=1.0, alpha=0.5)


def _search(iterations, depth=3, seed=0, widening=RULE) -> Search:
    search = Search(
        S1, budget=iterations, depth_limit=depth, beta=S1.search.beta, seed=seed, widening=widening
    )
    ids = itertools.count(1)
    search.index(search.start(), next(ids))
    search.ids = ids  # the "store" of these tests: ids in creation order
    return search


def _complete(search: Search, expand):
    rec = search.record_kin(expand.parent, expand.prefix, kin_result(expand.prefix.format()))
    search.index(rec.node, next(search.ids))
    if rec.queue_to:
        search.record_to(rec.node, 0.01)
    return rec


def _stuck(search: Search, node) -> bool:
    """Selection could not descend into any child of ``node`` (it had to widen)."""
    return all(search._descend(c) is None for c in node.children)


def _check_bound(search: Search, forced: dict) -> None:
    for node in search.nodes.values():
        bound = max(RULE.limit(node.visits), forced.get(node.id, 0))
        assert RULE.held(node) <= bound, (node.prefix.format(), node.visits)


def _drive_checked(search: Search, parallel: int, rng=None) -> dict:
    """Run to the end; after every result check the bound. ``forced``: node id -> the
    children it held after its last expansion beyond the bound (the allowed exception)."""
    forced: dict[int, int] = {}
    pending = []
    while True:
        while len(pending) < parallel and (e := search.choose()) is not None:
            parent = e.parent
            if RULE.held(parent) > RULE.limit(parent.visits):  # widened beyond the bound
                assert _stuck(search, parent), parent.prefix.format()
                forced[parent.id] = RULE.held(parent)
            pending.append(e)
        if not pending:
            return forced
        _complete(search, pending.pop(int(rng.integers(len(pending))) if rng is not None else 0))
        _check_bound(search, forced)


def _first_depth(search: Search, depth: int) -> int | None:
    """The iteration whose result created the first node of ``depth`` (None: never)."""
    while (e := search.choose()) is not None:
        if _complete(search, e).node.depth >= depth:
            return search.iterations
    return None


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_no_node_holds_more_than_the_bound(seed):
    """One worker: after every result v holds ≤ ⌈k·N(v)^α⌉ children unless it had no
    feasible, non-exhausted child to descend into when it was widened."""
    search = _search(iterations=300, seed=seed)
    forced = {}
    while (e := search.choose()) is not None:
        parent = e.parent
        if RULE.held(parent) > RULE.limit(parent.visits):
            assert not any(
                c.status == NodeStatus.FEASIBLE and not c.exhausted for c in parent.children
            )
            forced[parent.id] = RULE.held(parent)
        _complete(search, e)
        _check_bound(search, forced)
    assert search.iterations == 300
    assert RULE.held(search.root) == RULE.limit(300) < len(successors(search.root.mode, S1))


def test_bound_holds_with_parallel_out_of_order_results():
    """Three in flight, results out of order: the bound holds, the budget is spent, no stall."""
    search = _search(iterations=200)
    _drive_checked(search, parallel=3, rng=np.random.default_rng(1))
    assert search.finished and search.iterations == 200 == search.root.visits
    for node in search.nodes.values():
        assert node.visits >= sum(c.visits for c in node.children)


@pytest.mark.parametrize("seed", [0, 1, 2, 3, 4])
def test_widening_reaches_depth_3_sooner(seed):
    """Same seed and results: the first depth-3 node comes at an earlier iteration."""
    full = _first_depth(_search(iterations=1000, seed=seed, widening=None), 3)
    widening = _first_depth(_search(iterations=1000, seed=seed), 3)
    assert widening is not None and full is not None
    assert widening < full


def test_widening_still_exhausts_the_tree():
    """Depth 1: every successor is still tried; the root is exhausted after |Γ(c_init)|."""
    search = _search(iterations=1000, depth=1)
    _drive_checked(search, parallel=1)
    assert search.exhausted and search.finished
    assert search.iterations == len(successors(search.root.mode, S1))


def test_full_is_the_default():
    """The shipped scenarios and a [search] table without the key select "full"."""
    assert S1.search.expansion == "full" and Search(S1, 10, 3, 1.0, 0).widening is None
    text = TEXT.replace('expansion = "full"', "").replace("widening_k = 1.0", "")
    assert parse_scenario(text).search.expansion == "full"
    chosen = parse_scenario(TEXT.replace('expansion = "full"', 'expansion = "widening"'))
    assert Search(chosen, 10, 3, 1.0, 0).widening == Widening(1.0, 0.5)


def test_the_bound_is_ceil_k_n_alpha():
    """⌈k·N^α⌉: 0 children before any visit, ⌈√N⌉ by default, k and α as given."""
    assert [RULE.limit(n) for n in (0, 1, 2, 4, 5, 9, 10)] == [0, 1, 2, 2, 3, 3, 4]
    assert Widening(2.0, 0.25).limit(16) == 4 and Widening(0.5, 0.5).limit(1) == 1


@pytest.mark.parametrize(
    "line,field,message",
    [
        ('expansion = "wide"', "search.expansion", "valid: full, widening"),
        ("widening_k = 0.0", "search.widening_k", "must be a number > 0"),
        ("widening_k = -1", "search.widening_k", "must be a number > 0"),
        ('widening_k = "one"', "search.widening_k", "must be a finite number"),
        ("widening_alpha = 1.0", "search.widening_alpha", "0 < α < 1"),
        ("widening_alpha = 0", "search.widening_alpha", "0 < α < 1"),
    ],
)
def test_bad_settings_are_refused_in_one_line(line, field, message):
    """A bad expansion rule names the file and the field, in one line."""
    key = line.split(" =")[0]
    old = next(x for x in TEXT.splitlines() if x.startswith(key + " "))
    with pytest.raises(ScenarioError) as err:
        parse_scenario(TEXT.replace(old, line), source="bad.toml")
    text = str(err.value)
    assert text.startswith(f"bad.toml: {field}: ") and message in text and "\n" not in text


def test_settings_check_themselves():
    """SearchSettings refuses a bad rule on construction (not only when read from a file)."""
    with pytest.raises(ScenarioError, match="valid: full, widening"):
        SearchSettings(3, 1.0, 10, 3, 0, expansion="progressive")
    with pytest.raises(ScenarioError, match="0 < α < 1"):
        SearchSettings(3, 1.0, 10, 3, 0, expansion="widening", widening_alpha=1.5)


def test_refused_successors_take_no_slot():
    """A successor found infeasible is not held: after three refused children and one
    feasible (N = 4, bound 2) the root widens rather than descend; counted as held, its
    four tried successors would send selection into the feasible child."""
    search = _search(iterations=50)
    verdicts = [False, False, False, True]
    for feasible in verdicts:
        e = search.choose()
        assert e.parent is search.root
        result = kin_result(e.prefix.format())
        result = KinematicResult(feasible, result.j_kin, result.configurations, status="fake")
        rec = search.record_kin(e.parent, e.prefix, result)
        search.index(rec.node, next(search.ids))
    root = search.root
    assert root.visits == 4 and RULE.limit(4) == 2 and root.next_successor == 4
    assert RULE.held(root) == 1 and RULE.may_widen(root)
    assert search.choose().parent is root  # the next expansion widens the root
