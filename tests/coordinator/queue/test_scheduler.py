"""The job queue over real Zenoh (loopback, scouting off) with real worker processes."""

from __future__ import annotations

import os
import signal

from locoman.common.transport import open_client
from locoman.coordinator import store
from locoman.coordinator.queue.service import submit_run
from locoman.workers.pool import Pool
from locoman.workers.service import WorkerConfig
from tests.coordinator.conftest import wait_for
from tests.e2e.fuzzwire import forged_kin
from tests.paper import paper_file


def _pool(c, solver, count):
    return Pool(WorkerConfig(connect=c.listen, cluster=c.keys.cluster, solver=solver), count)


def _run_to_end(c, run_id, timeout=60.0):
    wait_for(lambda: run_id in c.scheduler.finished, timeout, step=lambda: c.step(0.05))


def _jobs(c, run_id):
    with c.engine.begin() as conn:
        return (
            conn.execute(
                store.jobs.select().where(store.jobs.c.run_id == run_id).order_by(store.jobs.c.id)
            )
            .mappings()
            .all()
        )


def _check_tree(c, run_id):
    with c.engine.begin() as conn:
        rows = store.run_nodes(conn, run_id)
        run = store.get_run(conn, run_id)
        assert not store.active_jobs(conn, run_id)
    root = next(r for r in rows if r["parent_id"] is None)
    assert root["visits"] == run["iterations_done"]
    for r in rows:
        assert r["visits"] >= sum(k["visits"] for k in rows if k["parent_id"] == r["id"])
    return rows


def test_instant_run_completes_with_invariants(coordinator):
    """Two instant workers finish a 40-iteration run; tree invariants hold, nothing left."""
    c = coordinator()
    run_id = submit_run(c.engine, paper_file("scenario1"), iterations=40, seed=3)
    with _pool(c, "instant", 2):
        _run_to_end(c, run_id)
    rows = _check_tree(c, run_id)
    assert len(rows) == 41
    assert c.scheduler.stats["to_done"] >= 1


def test_scenario_text_goes_once_per_worker(coordinator):
    """Jobs name the scenario by digest: each worker gets its text with its first job only."""
    c = coordinator()
    run_id = submit_run(c.engine, paper_file("scenario1"), iterations=15, seed=1)
    with _pool(c, "instant", 1):
        _run_to_end(c, run_id)
    assert c.scheduler.stats["leased"] >= 15
    assert c.scheduler.stats["scenario_texts_sent"] == 1
    assert c.scheduler.stats["scenario_resent"] == 0


def test_a_worker_missing_the_scenario_gets_the_text_with_the_retry(coordinator):
    """If the coordinator wrongly believes a worker holds the digest, the worker answers
    MissingScenario and the retry carries the text; the run completes."""
    c = coordinator()
    run_id = submit_run(c.engine, paper_file("scenario1"), iterations=5, seed=1)
    c.pickup()
    digest = c.scheduler.runs[run_id].scenario_digest
    join = c.scheduler.registry.join

    def believed_holding(conn, kind, worker_id):
        worker = join(conn, kind, worker_id)
        if worker is not None:
            worker.scenarios.add(digest)
        return worker

    c.scheduler.registry.join = believed_holding
    with _pool(c, "instant", 1):
        _run_to_end(c, run_id)
    assert c.scheduler.stats["scenario_resent"] == 1
    assert c.scheduler.stats["scenario_texts_sent"] == 1 and c.scheduler.stats["requeued"] == 1
    assert len(_check_tree(c, run_id)) == 6


def test_lease_expiry_requeues_and_late_result_is_ignored(coordinator):
    """An expired lease requeues the job to another worker; the frozen holder's late result
    is rejected."""
    c = coordinator(lease_s={"kin": 2.0}, max_attempts=5)
    run_id = submit_run(c.engine, paper_file("scenario1"), iterations=1, depth=1, seed=0)
    with _pool(c, "sleep:0.5", 2):
        wait_for(
            lambda: any(j["status"] == "leased" for j in _jobs(c, run_id)),
            20,
            step=lambda: c.step(0.05),
        )
        frozen = next(j for j in _jobs(c, run_id) if j["status"] == "leased")["worker"]
        pid = int(frozen.split("-")[-2])
        os.kill(pid, signal.SIGSTOP)
        try:
            _run_to_end(c, run_id)
        finally:
            os.kill(pid, signal.SIGCONT)
        wait_for(lambda: c.scheduler.stats["rejected_results"] >= 1, 10, step=lambda: c.step(0.05))
    (job,) = _jobs(c, run_id)
    assert job.status == "done" and job.attempts == 2 and job.worker != frozen
    assert c.scheduler.stats["leases_expired"] == 1
    assert len(_check_tree(c, run_id)) == 2


def test_sigkilled_worker_costs_one_retry_and_no_node(coordinator):
    """SIGKILL mid-job: liveliness DELETE requeues it; one extra attempt, no lost node."""
    c = coordinator(lease_s={"kin": 60.0})
    run_id = submit_run(c.engine, paper_file("scenario1"), iterations=1, depth=1, seed=0)
    with _pool(c, "sleep:1.5", 2):
        wait_for(
            lambda: any(j["status"] == "leased" for j in _jobs(c, run_id)),
            20,
            step=lambda: c.step(0.05),
        )
        victim = next(j for j in _jobs(c, run_id) if j["status"] == "leased")["worker"]
        os.kill(int(victim.split("-")[-2]), signal.SIGKILL)
        _run_to_end(c, run_id)
    (job,) = _jobs(c, run_id)
    assert job.status == "done" and job.attempts == 2 and job.worker != victim
    assert c.scheduler.stats["workers_lost"] >= 1 and c.scheduler.stats["leases_expired"] == 0
    assert len(_check_tree(c, run_id)) == 2


def test_bad_and_duplicate_wire_messages_are_counted_not_fatal(coordinator):
    """Garbage on the results key and a replayed result are counted; the run goes on."""
    c = coordinator()
    run_id = submit_run(c.engine, paper_file("scenario1"), iterations=6, seed=1)
    client = open_client(c.listen)
    try:
        with _pool(c, "instant", 1):
            wait_for(lambda: c.scheduler.stats["kin_done"] >= 1, 20, step=lambda: c.step(0.05))
            done = next(j for j in _jobs(c, run_id) if j["status"] == "done")
            client.put(c.keys.results, b"\x93not msgpack at all")
            client.put(
                c.keys.results,
                forged_kin(done["id"], "intruder", "0" * 32).encode(),
            )
            _run_to_end(c, run_id)
    finally:
        client.close()
    assert c.scheduler.stats["bad_messages"] == 1
    assert c.scheduler.stats["rejected_results"] >= 1
    rows = _check_tree(c, run_id)
    assert len(rows) == 7 and all(r["kin_status"] != "dup" for r in rows)


def test_coordinator_restart_resumes_the_run(coordinator, tmp_path):
    """A coordinator stopped mid-run resumes on the same DB: tree intact, budget completed."""
    db = tmp_path / "restart.db"
    c1 = coordinator(db=db)
    run_id = submit_run(c1.engine, paper_file("scenario1"), iterations=30, seed=2)
    c1.pickup()
    with _pool(c1, "sleep:0.05", 2):
        wait_for(lambda: c1.scheduler.runs[run_id].iterations >= 8, 30, step=lambda: c1.step(0.05))
        c1.close()  # abrupt: leased jobs stay leased in the DB
    engine = store.open_store(db)
    with engine.begin() as conn:
        before = {r["id"]: r["prefix"] for r in store.run_nodes(conn, run_id)}
        assert store.get_run(conn, run_id)["status"] == "running"
    engine.dispose()
    c2 = coordinator(db=db)
    assert run_id in c2.scheduler.runs
    with _pool(c2, "instant", 2):
        _run_to_end(c2, run_id)
    rows = _check_tree(c2, run_id)
    after = {r["id"]: r["prefix"] for r in rows}
    assert all(after[k] == v for k, v in before.items())
    with c2.engine.begin() as conn:
        assert store.get_run(conn, run_id)["iterations_done"] == 30
