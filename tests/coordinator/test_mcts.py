"""MCTS over prefixes (eq. 11-17) with a fake, in-process job completion."""

from __future__ import annotations

import math

import numpy as np

from common.modes import all_modes, is_goal_mode, successors
from coordinator import store
from coordinator.mcts import INFEASIBLE_COST, Search
from tests.coordinator.conftest import complete_kin, drive, new_search, select


def _tree(engine, run_id):
    with engine.begin() as conn:
        return [
            (n["prefix"], n["status"], n["visits"], round(n["cost_sum"], 9))
            for n in store.run_nodes(conn, run_id)
        ]


def _job(conn, job_id: int) -> dict:
    """The jobs row ``job_id`` as a dict."""
    return dict(conn.execute(store.jobs.select().where(store.jobs.c.id == job_id)).mappings().one())


def test_selection_follows_eq17(engine):
    """Once the root is fully expanded the next expansion descends into argmin of eq. (17)."""
    search = new_search(engine, iterations=500, depth=2)
    width = len(successors(search.root.mode, search.scenario))
    for _ in range(width):
        complete_kin(engine, search, select(engine, search).job_id)
    root = search.root
    feasible = [c for c in root.children if c.status == "feasible"]

    def eq17(c):
        return c.cost_sum / c.visits - search.beta * math.sqrt(
            math.log(root.visits) / (c.visits + 1)
        )

    best = min(feasible, key=lambda c: (eq17(c), c.id))
    assert select(engine, search).parent is best


def test_virtual_loss_spreads_parallel_selections(engine):
    """With tied children, W selections in flight go to W different subtrees."""
    search = new_search(engine, iterations=500, depth=2)
    width = len(successors(search.root.mode, search.scenario))
    for _ in range(width):
        complete_kin(engine, search, select(engine, search).job_id)
    for c in search.root.children:  # tie every child's mean cost
        c.cost_sum = 0.5 * c.visits
    parents = [select(engine, search).parent.id for _ in range(4)]
    assert len(set(parents)) == 4
    assert search.root.in_flight == 4


def test_exhaustion_ends_the_run_early(engine):
    """Depth 1: after |Γ(c_init)| expansions the root is exhausted and the run says so."""
    search = new_search(engine, iterations=1000, depth=1)
    drive(engine, search)
    width = len(successors(search.root.mode, search.scenario))
    assert search.exhausted and search.finished
    assert search.iterations == width
    assert select(engine, search) is None
    status, reason = search.end_reason()
    assert status == "exhausted" and "exhausted" in reason


def test_same_seed_same_tree(tmp_path):
    """The expansion order is drawn from the seeded generator: same seed, same tree."""
    trees = []
    for k, seed in enumerate((7, 7, 8)):
        eng = store.open_store(tmp_path / f"r{k}.db")
        search = new_search(eng, iterations=60, depth=3, seed=seed)
        drive(eng, search)
        trees.append(_tree(eng, search.run_id))
        eng.dispose()
    assert trees[0] == trees[1]
    assert trees[0] != trees[2]


def test_visit_invariants_with_parallel_out_of_order_results(engine):
    """Root visits = completed iterations; a node's visits ≥ the sum of its children's."""
    search = new_search(engine, iterations=120, depth=3)
    drive(engine, search, parallel=3, rng=np.random.default_rng(1))
    assert search.finished and search.iterations == 120
    with engine.begin() as conn:
        rows = store.run_nodes(conn, search.run_id)
    root = next(r for r in rows if r["parent_id"] is None)
    assert root["visits"] == 120
    for r in rows:
        kids = [c["visits"] for c in rows if c["parent_id"] == r["id"]]
        assert r["visits"] >= sum(kids)


def test_tree_reloads_identically_from_the_store(engine):
    """Search.load rebuilds visits, costs and in-flight counts from the database."""
    search = new_search(engine, iterations=80, depth=3)
    for _ in range(30):
        complete_kin(engine, search, select(engine, search).job_id)
    inflight = [select(engine, search) for _ in range(3)]
    with engine.begin() as conn:
        again = Search.load(conn, search.run_id)
    assert again.root.in_flight == 3 and again.iterations == search.iterations
    for node_id, node in search.nodes.items():
        other = again.nodes[node_id]
        assert (other.visits, other.cost_sum, other.exhausted, other.next_successor) == (
            node.visits,
            node.cost_sum,
            node.exhausted,
            node.next_successor,
        )
    assert {e.parent.id for e in inflight} <= set(again.nodes)


def test_infeasible_child_backs_up_the_penalty(engine):
    """An infeasible child adds one visit of cost 1.0 along the path (no progress)."""
    search = new_search(engine, iterations=10, depth=3)
    exp = select(engine, search)
    with engine.begin() as conn:
        job = _job(conn, exp.job_id)
        child = search.record_kin(conn, job, False, float("nan"), None, {})
    assert child.status == "infeasible" and child.exhausted
    assert search.root.visits == 1 and search.root.cost_sum == INFEASIBLE_COST


def test_to_correction_adds_cost_not_visits(engine):
    """A goal-reaching child queues a TO job; its J_TO (eq. 15) is added to cost_sum only."""
    search = new_search(engine, iterations=10, depth=3)
    exp = select(engine, search)
    with engine.begin() as conn:
        job = _job(conn, exp.job_id)
        goal = next(m for m in all_modes(search.scenario) if is_goal_mode(m, search.scenario))
        job["prefix"] = job["prefix"].rsplit(";", 1)[0] + ";" + goal.format()
        child = search.record_kin(conn, job, True, 0.0, None, {})
        assert child.goal and child.terminal and search.to_pending == 1
        to_job = dict(
            conn.execute(store.jobs.select().where(store.jobs.c.id == search.new_jobs.pop()))
            .mappings()
            .one()
        )
        j_to = search.record_to(conn, to_job, True, 0.25, 1000.0)
    assert math.isclose(j_to, 0.25 + search.w_jerk * 1000.0)
    assert search.root.visits == 1 and math.isclose(search.root.cost_sum, j_to)
    assert child.visits == 1 and search.to_pending == 0


def test_box_in_the_goal_region_off_the_table_is_not_a_goal(engine):
    """J_kin = 0 without the goal mode (a box in flight over X_goal) queues no TO job."""
    search = new_search(engine, iterations=10, depth=3)
    exp = select(engine, search)
    with engine.begin() as conn:
        job = _job(conn, exp.job_id)
        child = search.record_kin(conn, job, True, 0.0, None, {})
    assert not child.goal and search.to_pending == 0 and not search.new_jobs
