"""The shared result cache (coordinator/store/cache.py): hits, misses, the key, --no-cache."""

from __future__ import annotations

import json
import logging

import pytest
from sqlalchemy import func, select, update
from typer.testing import CliRunner

from locoman.common.messages import KinResult, ToResult
from locoman.common.scenario_files import parse_scenario, resolve
from locoman.common.statuses import RunStatus
from locoman.coordinator import store
from locoman.coordinator.cli import app
from locoman.coordinator.owners.run import RunRecorder
from locoman.coordinator.queue import gate
from locoman.coordinator.queue.service import submit_run
from locoman.coordinator.store import cache
from locoman.workers.scenarios import w_jerk
from tests.coordinator.conftest import select as select_job
from tests.coordinator.conftest import wait_for
from tests.coordinator.fakes import kin_result, to_result

BASE = resolve("scenario1").read_text(encoding="utf-8")
PREFIX = (
    "left_hand=free,right_hand=free,left_foot=floor:stick,right_foot=floor:stick,"
    "box_bottom=floor:stick"
)
NODE_SKIP = ("id", "run_id", "parent_id", "kin_job_id", "created_at")
SOLUTION_SKIP = ("id", "run_id", "node_id", "job_id", "created_at")


def new_run(engine, seed: int, use_cache: bool = True, iterations: int = 50) -> RunRecorder:
    run_id = submit_run(
        engine, "scenario1", iterations=iterations, depth=3, seed=seed, use_cache=use_cache
    )
    with engine.begin() as conn:
        return RunRecorder.load(conn, run_id)


def solve(run: RunRecorder, job: dict) -> KinResult | ToResult:
    """A fake worker's accepted answer to ``job`` (the instant fakes of fakes.py)."""
    if job.kind == "kin":
        return KinResult(job_id=job.id, attempt=1, worker="w", result=kin_result(job.prefix))
    result = to_result(w_jerk(run.scenario))
    return ToResult(job_id=job.id, attempt=1, worker="w", result=result)


def drive(engine, run: RunRecorder, answer=None) -> None:
    """One worker behind the cache: each job is replayed on a hit, else solved (by
    ``answer(run, job)``, default ``solve``) and recorded through the gate (which writes
    the cache), TO jobs right after their kin job."""
    answer = answer or solve
    while (job := select_job(engine, run)) is not None:
        todo = [job]
        while todo:
            job = todo.pop(0)
            with engine.begin() as conn:
                new = gate.replay(conn, run, job)
                if new is None:
                    new = gate.apply(conn, run, job, answer(run, job).result)
            todo.extend(new)
    with engine.begin() as conn:
        store.update_run(conn, run.run_id, status=RunStatus.DONE)


def entries(engine) -> list[tuple]:
    with engine.begin() as conn:
        rows = conn.execute(select(store.result_cache).order_by(store.result_cache.c.id))
        return [tuple(r) for r in rows]


def hits(engine, run_id: int) -> dict[str, int]:
    with engine.begin() as conn:
        rows = conn.execute(
            select(store.jobs.c.kind, func.count())
            .where(store.jobs.c.run_id == run_id, store.jobs.c.cached)
            .group_by(store.jobs.c.kind)
        )
        return dict(rows.all())


def stored(engine, run_id: int) -> tuple[dict, dict]:
    """A run's node and solution rows by prefix, without ids and times."""
    with engine.begin() as conn:
        rows = store.run_nodes(conn, run_id)
        prefix = {r["id"]: r["prefix"] for r in rows}
        nodes = {
            r["prefix"]: {
                "parent": prefix.get(r["parent_id"]),
                **{k: v for k, v in r.items() if k not in NODE_SKIP},
            }
            for r in rows
        }
        sols = conn.execute(select(store.solutions).where(store.solutions.c.run_id == run_id))
        solutions = {
            prefix[s["node_id"]]: {k: v for k, v in s.items() if k not in SOLUTION_SKIP}
            for s in sols.mappings()
        }
    return nodes, solutions


def keys(text: str) -> dict[str, cache.CacheKey]:
    scenario = parse_scenario(text)
    return {kind: cache.cache_key(scenario, kind, PREFIX) for kind in ("kin", "to")}


def edited(old: str, new: str) -> str:
    assert BASE.count(old) == 1, old
    return BASE.replace(old, new)


def test_a_fresh_database_misses_and_fills_the_cache(engine):
    """On a fresh database the first job misses; every real result is written once."""
    run = new_run(engine, seed=1)
    job = select_job(engine, run)
    with engine.begin() as conn:
        assert run.cache.lookup(conn, job) is None
        assert gate.replay(conn, run, job) is None
        gate.apply(conn, run, job, solve(run, job).result)
    drive(engine, run)
    assert hits(engine, run.run_id) == {}
    with engine.begin() as conn:
        done = conn.execute(
            select(func.count()).where(
                store.jobs.c.run_id == run.run_id, store.jobs.c.status == "done"
            )
        ).scalar_one()
    assert len(entries(engine)) == done and all(e[-1] == 0 for e in entries(engine))


def test_a_second_run_hits_and_stores_what_an_uncached_run_stores(engine):
    """Another seed on the same database hits, and its nodes and solutions are those of the
    same run with --no-cache, column by column."""
    drive(engine, new_run(engine, seed=1))
    cached = new_run(engine, seed=2)
    drive(engine, cached)
    uncached = new_run(engine, seed=2, use_cache=False)
    drive(engine, uncached)
    got = hits(engine, cached.run_id)
    assert got.get("kin", 0) >= 20 and got.get("to", 0) >= 1
    assert stored(engine, cached.run_id) == stored(engine, uncached.run_id)
    with engine.begin() as conn:
        rows = store.run_nodes(conn, cached.run_id)
        assert sum(r["feasible"] is not None for r in rows) == len(rows) - 1


def test_no_cache_reads_and_writes_nothing(engine):
    """A --no-cache run leaves every cache row (and its hit count) as it was, and hits nothing."""
    drive(engine, new_run(engine, seed=1))
    before = entries(engine)
    run = new_run(engine, seed=1, use_cache=False)
    assert not run.cache.enabled
    drive(engine, run)
    assert entries(engine) == before
    assert hits(engine, run.run_id) == {}


def test_a_bad_entry_is_a_miss_with_one_warning(engine, caplog):
    """A cached blob that does not decode is a miss: one warning line, the entry replaced."""
    drive(engine, new_run(engine, seed=1))
    run = new_run(engine, seed=1)
    job = select_job(engine, run)
    with engine.begin() as conn:
        key = run.cache.key(conn, job)
    table = store.result_cache
    where = [table.c[k] == v for k, v in key.values().items()]
    with engine.begin() as conn:
        conn.execute(update(table).where(*where).values(result=b"\xc1 not msgpack"))
    with caplog.at_level(logging.WARNING, logger="locoman.cache"):
        with engine.begin() as conn:
            assert gate.replay(conn, run, job) is None
            gate.apply(conn, run, job, solve(run, job).result)
    (record,) = caplog.records
    assert "unusable" in record.getMessage() and "\n" not in record.getMessage()
    drive(engine, run)
    again = new_run(engine, seed=1)
    first = select_job(engine, again)
    with engine.begin() as conn:
        assert again.cache.lookup(conn, first) is not None


@pytest.mark.parametrize(
    ("old", "new", "changed"),
    [
        ("w_posture = 1.0 ", "w_posture = 2.0 ", {"kin", "to"}),
        ("max_iterations = 150", "max_iterations = 151", {"kin", "to"}),
        ("knots_per_stage = 8", "knots_per_stage = 9", {"to"}),
        ("w_jerk = 1e-9 ", "w_jerk = 2e-9 ", {"to"}),
        ("mass = 1.0 ", "mass = 1.5 ", {"kin", "to"}),
        ("size = [0.60, 1.00, 0.80]", "size = [0.60, 1.00, 0.90]", {"kin", "to"}),
        ("seed = 0 ", "seed = 7 ", set()),
        ("iterations = 250", "iterations = 1000", set()),
        ('rules = "discovery" ', 'rules = "paper" ', set()),
        ("depth = 3 ", "depth = 4 ", set()),
        ('name = "scenario1"', 'name = "scenario1-copy"', set()),
        ("mass = 1.0 ", "mass = 1", set()),
        ("# Scenario 1 of the paper", "# another comment\n\n# Scenario 1 of the paper", set()),
    ],
)
def test_the_key_follows_what_a_solve_depends_on(old, new, changed):
    """Solver settings, box and table change the key (TO settings only the TO key);
    [search], the name, comments and 1 vs 1.0 do not."""
    base, other = keys(BASE), keys(edited(old, new))
    assert {kind for kind in base if base[kind] != other[kind]} == changed
    assert all(other[kind].prefix == PREFIX for kind in other)


def test_hits_appear_in_locoman_status(tmp_path):
    """`locoman status --json` counts a run's hits per kind; the text line shows them."""
    db = str(tmp_path / "s.db")
    engine = store.open_store(db)
    drive(engine, new_run(engine, seed=1))
    run = new_run(engine, seed=3)
    drive(engine, run)
    off = new_run(engine, seed=3, use_cache=False)
    drive(engine, off)
    want = hits(engine, run.run_id)
    engine.dispose()
    runner = CliRunner()
    out = runner.invoke(app, ["status", str(run.run_id), "--json", "--db", db])
    assert out.exit_code == 0, out.output
    p = json.loads(out.output)
    assert p["use_cache"] is True and p["cache_hits"] == sum(want.values()) > 0
    assert (p["cache_hits_kin"], p["cache_hits_to"]) == (want.get("kin", 0), want.get("to", 0))
    listing = json.loads(runner.invoke(app, ["status", "--json", "--db", db]).output)
    assert [r["cache_hits"] for r in listing["runs"]] == [0, p["cache_hits"], 0]
    out = runner.invoke(app, ["status", "--db", db]).output.splitlines()
    text = [line for line in out if line.startswith("run ")]  # one per run
    assert f"cache hits {p['cache_hits']}" in text[1] and "cache off" in text[2]


def test_the_scheduler_answers_cached_jobs_without_publishing(coordinator, tmp_path):
    """With every solve cached (same scenario and seed), a run ends without one job leased
    and with the tree of the run that paid for the solves."""
    from locoman.workers.pool import Pool
    from locoman.workers.service import WorkerConfig

    db = tmp_path / "c.db"
    engine = store.open_store(db)
    first = new_run(engine, seed=4, iterations=30)
    drive(engine, first)
    engine.dispose()
    c = coordinator(db=db)
    run_id = submit_run(c.engine, "scenario1", iterations=30, depth=3, seed=4)
    c.pickup()
    config = WorkerConfig(connect=c.listen, cluster=c.keys.cluster, solver="instant")
    with Pool(config, 1):
        wait_for(lambda: run_id in c.scheduler.finished, 60, step=lambda: c.step(0.05))
    assert c.scheduler.stats["leased"] == 0
    assert c.scheduler.stats["cache_hits"] == sum(hits(c.engine, run_id).values()) > 30
    assert stored(c.engine, run_id) == stored(c.engine, first.run_id)
