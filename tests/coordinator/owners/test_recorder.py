"""The recorder: the tree's decisions as rows, and the tree rebuilt from them."""

from __future__ import annotations

import dataclasses
import json

import numpy as np

from locoman.common import wire
from locoman.common.results import KinematicResult, TrajectoryResult
from locoman.coordinator import store
from locoman.coordinator.owners.run import RunRecorder
from locoman.coordinator.store import codec
from locoman.coordinator.store.schema import KIN_COLUMN
from tests.coordinator.conftest import complete_kin, drive, new_run, record_root_to, select


def _tree(engine, run_id):
    with engine.begin() as conn:
        return [
            (n["prefix"], n["status"], n["visits"], round(n["cost_sum"], 9))
            for n in store.run_nodes(conn, run_id)
        ]


def test_rows_mirror_the_tree(tmp_path):
    """After a driven run, every node row holds the in-memory node's statistics."""
    engine = store.open_store(tmp_path / "m.db")
    run = new_run(engine, iterations=40, depth=3, seed=4)
    drive(engine, run, parallel=2, rng=np.random.default_rng(0))
    with engine.begin() as conn:
        rows = {r["id"]: r for r in store.run_nodes(conn, run.run_id)}
        assert store.get_run(conn, run.run_id)["iterations_done"] == 40
    assert rows.keys() == run.search.nodes.keys()
    for node_id, node in run.search.nodes.items():
        row = rows[node_id]
        assert (row["prefix"], row["status"], row["visits"], row["exhausted"]) == (
            node.prefix.format(),
            node.status,
            node.visits,
            node.exhausted,
        )
        assert abs(row["cost_sum"] - node.cost_sum) < 1e-9
    engine.dispose()


def test_same_seed_same_rows(tmp_path):
    """Same seed, same rows (prefix, status, visits, cost); another seed differs."""
    trees = []
    for k, seed in enumerate((7, 7, 8)):
        eng = store.open_store(tmp_path / f"r{k}.db")
        run = new_run(eng, iterations=60, depth=3, seed=seed)
        drive(eng, run)
        trees.append(_tree(eng, run.run_id))
        eng.dispose()
    assert trees[0] == trees[1] and trees[0] != trees[2]


def test_tree_reloads_identically_from_the_store(engine):
    """RunRecorder.load rebuilds visits, costs, exhaustion and in-flight counts."""
    run = new_run(engine, iterations=80, depth=3)
    for _ in range(30):
        complete_kin(engine, run, select(engine, run).id)
    inflight = [select(engine, run) for _ in range(3)]
    with engine.begin() as conn:
        again = RunRecorder.load(conn, run.run_id)
    search, other = run.search, again.search
    assert other.root.in_flight == 3 and other.iterations == search.iterations
    for node_id, node in search.nodes.items():
        o = other.nodes[node_id]
        assert (o.prefix, o.visits, o.exhausted, o.next_successor, o.order) == (
            node.prefix,
            node.visits,
            node.exhausted,
            node.next_successor,
            node.order,
        )
        assert abs(o.cost_sum - node.cost_sum) < 1e-9
    assert {j.node_id for j in inflight} <= set(other.nodes)
    assert other.rng.bit_generator.state == search.rng.bit_generator.state
    for job in inflight:  # results of jobs selected before the reload still apply
        complete_kin(engine, again, job.id)
    assert other.iterations == search.iterations + 3


def test_node_columns_are_the_kinematic_result_fields(engine):
    """Every KinematicResult wire field lands in the nodes column of its name."""
    run = new_run(engine, iterations=5)
    job = select(engine, run)
    result = KinematicResult(
        True,
        0.3,
        ((np.zeros(3), np.ones(7)),) * 2,
        solve_time_s=1.5,
        iterations=12,
        status="Solve_Succeeded",
        max_violation=1e-7,
        attempts=2,
        warm=True,
        residuals={"a": 0.1},
        solver="ipopt",
    )
    with engine.begin() as conn:
        store.finish_job(conn, job.id, "done")
        run.kin_done(conn, job, result)
        row = next(r for r in store.run_nodes(conn, run.run_id) if r["kin_job_id"] == job.id)
    stored = {}
    for name in wire.schema(KinematicResult):
        value = row[KIN_COLUMN.get(name, name)]
        if name == "configurations":
            value = codec.decode_configurations(value)
        elif name == "residuals":
            value = json.loads(value)
        stored[name] = value
    assert KinematicResult(**stored) == result


def test_solution_columns_are_the_trajectory_result_fields(engine):
    """Every TrajectoryResult wire field lands in the solutions column of its name."""
    run = new_run(engine, iterations=5)
    result = TrajectoryResult(
        False, True, 0.5, 3.0, [0.4, 0.6], None, failures=["x"], timings={"phase": 1}
    ).with_j_to(0.0)
    sol = record_root_to(engine, run, dataclasses.replace(result, solver="other"))
    names = set(wire.schema(TrajectoryResult))
    assert names <= set(sol.keys())
    assert sol["validated"] is False and sol["j_to"] == 1.0 and sol["solver"] == "other"
    assert sol["trajectory"] is None and sol["failures"] == '["x"]'
