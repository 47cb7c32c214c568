"""TO retries from a sibling's solution (coordinator/search/retry.py, the rules;
coordinator/owners/run.py, their use) on a real SQLite file."""

from __future__ import annotations

import hashlib

from locoman.common.messages import KinResult, ToResult
from locoman.common.results import TrajectoryResult
from locoman.coordinator import reports, store
from locoman.coordinator.cli.options import run_line
from locoman.coordinator.owners.run import RunRecorder
from locoman.coordinator.queue.service import submit_run
from locoman.coordinator.search import retry
from locoman.workers.scenarios import w_jerk
from tests.coordinator.conftest import select
from tests.coordinator.fakes import kin_result
from tests.coordinator.store.test_cache import drive as drive_through_cache


def _fails_first(prefix: str) -> bool:
    """The fake rule: half of the goal prefixes fail their first solve."""
    return int(hashlib.sha256(prefix.encode()).hexdigest()[:8], 16) % 2 == 0


def _to(run: RunRecorder, job: dict, validated: bool) -> ToResult:
    jerk = 10.0 + job.id  # distinct J_TO per solve
    r = TrajectoryResult(validated, validated, 0.0 if validated else 1.0, jerk, [0.5], None)
    r.with_j_to(w_jerk(run.scenario))
    return ToResult(job_id=job.id, attempt=1, worker="w", result=r)


def _run(engine, seed: int = 3) -> RunRecorder:
    run_id = submit_run(engine, "scenario1", iterations=120, depth=3, seed=seed)
    with engine.begin() as conn:
        return RunRecorder.load(conn, run_id)


def _drive(engine, run: RunRecorder, on_retry=None) -> None:
    """Fake workers: a first TO solve fails by ``_fails_first``, every retry validates;
    ``on_retry(node, j_old, before, after)`` sees each retried node's path as
    (cost_sum, visits) pairs just before and just after its result is recorded."""

    def state(node):
        return [(n.cost_sum, n.visits) for n in node.path()]

    while (job := select(engine, run)) is not None:
        todo = [job]
        while todo:
            job = todo.pop(0)
            with engine.begin() as conn:
                assert store.finish_job(conn, job.id, "done")
                if job.kind == "kin":
                    todo.extend(run.kin_done(conn, job, kin_result(job.prefix)))
                    continue
                guessed = job.guess_id is not None
                node = run.search.nodes[job.node_id]
                j_old, before = node.j_to, state(node)
                msg = _to(run, job, validated=guessed or not _fails_first(job.prefix))
                todo.extend(run.to_done(conn, job, msg.result))
                if guessed and on_retry is not None:
                    on_retry(node, j_old, before, state(node))


def _rows(engine, table):
    with engine.begin() as conn:
        return [dict(r) for r in conn.execute(table.select()).mappings()]


def test_a_failed_goal_prefix_is_retried_once_from_a_validated_sibling(engine):
    """Every first solve that failed while a sibling validated gets exactly one retry,
    seeded with a validated solution of a sibling (same parent, another goal mode);
    ``locoman status`` counts the retries and how many validated."""
    run = _run(engine)
    _drive(engine, run)
    assert run.finished and run.search.to_pending == 0
    nodes = {n["id"]: n for n in _rows(engine, store.nodes)}
    sols = {s["id"]: s for s in _rows(engine, store.solutions)}
    jobs = [j for j in _rows(engine, store.jobs) if j["kind"] == "to"]
    first = {j["node_id"]: j for j in jobs if j["guess_id"] is None}
    retries = [j for j in jobs if j["guess_id"] is not None]
    assert retries, "the fake run has failed goal prefixes with validated siblings"
    assert len({j["node_id"] for j in retries}) == len(retries)  # at most one per node
    by_job = {s["job_id"]: s for s in sols.values()}
    for j in retries:
        seed, node = sols[j["guess_id"]], nodes[j["node_id"]]
        assert seed["validated"] and seed["node_id"] != node["id"]
        assert nodes[seed["node_id"]]["parent_id"] == node["parent_id"]
        assert not by_job[first[node["id"]]["id"]]["validated"]
    parents_good = {nodes[s["node_id"]]["parent_id"] for s in sols.values() if s["validated"]}
    should = {
        n for n, j in first.items()
        if not by_job[j["id"]]["validated"] and nodes[n]["parent_id"] in parents_good
    }  # fmt: skip
    assert {j["node_id"] for j in retries} == should
    with engine.begin() as conn:
        p = reports.progress(conn, run.run_id)
    assert (p["retries"], p["retries_validated"]) == (len(retries), len(retries))
    assert p["validated"] == sum(1 for s in sols.values() if s["validated"])
    assert f"retries {len(retries)}/{len(retries)}" in run_line(p)


def test_a_retry_replaces_the_nodes_cost_along_its_path(engine):
    """A validated retry changes every cost sum on the node's path by J_new − J_old and
    adds no visit; the node's J_TO is the retry's, and the rows match the tree."""
    run = _run(engine)
    seen = []

    def check(node, j_old, before, after):
        seen.append(node)
        assert j_old == 1.0 and node.j_to < 1.0
        for (c0, v0), (c1, v1) in zip(before, after, strict=True):
            assert v1 == v0 and abs(c1 - (c0 + node.j_to - j_old)) < 1e-9

    _drive(engine, run, check)
    assert seen
    with engine.begin() as conn:
        reloaded = RunRecorder.load(conn, run.run_id).search.nodes
    for node_id, node in run.search.nodes.items():
        assert abs(reloaded[node_id].cost_sum - node.cost_sum) < 1e-9
        assert reloaded[node_id].j_to == node.j_to


def test_a_failed_retry_keeps_the_first_cost_and_seeds_nothing(engine):
    """A retry that fails as a job (JobFailed for good) leaves J_TO and the cost sums
    alone, and a failed retry result queues no further retry."""
    run = _run(engine)
    while (job := select(engine, run)) is not None:
        todo = [job]
        while todo:
            job = todo.pop(0)
            with engine.begin() as conn:
                store.finish_job(conn, job.id, "done")
                if job.kind == "kin":
                    todo.extend(run.kin_done(conn, job, kin_result(job.prefix)))
                elif job.guess_id is not None:
                    node = run.search.nodes[job.node_id]
                    costs = [n.cost_sum for n in node.path()]
                    run.to_failed(conn, job, "worker lost")
                    assert node.j_to == 1.0 and [n.cost_sum for n in node.path()] == costs
                else:
                    ok = not _fails_first(job.prefix)
                    todo.extend(run.to_done(conn, job, _to(run, job, ok).result))
    assert run.finished and run.search.to_pending == 0


def test_a_retry_has_its_own_cache_key(engine):
    """The cache keys a retry by its prefix and its guess's prefix, never the first
    solve's key, so a cached failure cannot answer a retry."""
    run = _run(engine)
    _drive(engine, run)
    (row, *_) = [j for j in _rows(engine, store.jobs) if j["guess_id"] is not None]
    job = store.JobRow.from_row(row)
    with engine.begin() as conn:
        key = run.cache.key(conn, job)
        first = run.cache.key(conn, job.replace(guess_id=None))
        seed = store.get_solution(conn, job.guess_id)
        seed_prefix = (
            conn.execute(store.nodes.select().where(store.nodes.c.id == seed["node_id"]))
            .mappings()
            .one()["prefix"]
        )
    assert key.prefix == f"{job.prefix}{retry.GUESS_MARK}{seed_prefix}"
    assert first.prefix == job.prefix and key != first


def test_a_second_run_replays_the_retries_from_the_cache(engine):
    """Through the gate and the cache, a second run of the same scenario replays first
    solves and retries alike: every TO job of it is a cache hit."""

    def answer(run, job):
        if job.kind == "kin":
            return KinResult(job_id=job.id, attempt=1, worker="w", result=kin_result(job.prefix))
        return _to(run, job, job.guess_id is not None or not _fails_first(job.prefix))

    def through_cache(run):
        drive_through_cache(engine, run, answer)

    through_cache(_run(engine))
    second = _run(engine)
    through_cache(second)
    to = [
        j for j in _rows(engine, store.jobs) if j["run_id"] == second.run_id and j["kind"] == "to"
    ]
    assert any(j["guess_id"] is not None for j in to)
    assert all(j["cached"] for j in to)


def test_an_unreadable_guess_is_one_warning_and_no_guess(engine, caplog):
    """A seed solution whose trajectory blob does not decode gives no guess (the retry
    is solved from the node's own configurations) and one warning line."""
    import logging

    run = _run(engine)
    _drive(engine, run)
    (row, *_) = [j for j in _rows(engine, store.jobs) if j["guess_id"] is not None]
    job = store.JobRow.from_row(row)
    with engine.begin() as conn:
        conn.execute(
            store.solutions.update()
            .where(store.solutions.c.id == job.guess_id)
            .values(trajectory=b"\xc1 not msgpack")
        )
        with caplog.at_level(logging.WARNING, logger="locoman.retry"):
            assert run.guess(conn, job) is None
    (line,) = [r.getMessage() for r in caplog.records if r.name == "locoman.retry"]
    assert "unusable as a guess" in line and "\n" not in line
