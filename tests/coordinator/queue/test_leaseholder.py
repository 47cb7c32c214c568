"""Results only from the leaseholder: forged, stale and unknown messages change nothing."""

from __future__ import annotations

from locoman.common.messages import JobFailed, Ready
from locoman.common.transport import open_client
from locoman.coordinator import store
from locoman.coordinator.queue.service import submit_run
from locoman.workers.pool import Pool
from locoman.workers.service import WorkerConfig
from tests.coordinator.conftest import wait_for
from tests.e2e.fuzzwire import forged_kin
from tests.paper import paper_file


def _pool(c, solver, count=1):
    return Pool(WorkerConfig(connect=c.listen, cluster=c.keys.cluster, solver=solver), count)


def _leased(c, run_id):
    for job in c.scheduler.jobs.values():
        if job.run_id == run_id and job.status == "leased":
            return job
    return None


def _tree(c, run_id):
    with c.engine.begin() as conn:
        rows = store.run_nodes(conn, run_id)
        jobs = conn.execute(store.jobs.select().where(store.jobs.c.run_id == run_id)).all()
    return [(r["prefix"], r["status"], r["visits"], r["cost_sum"]) for r in rows], jobs


def test_forged_result_with_the_wrong_token_changes_nothing(coordinator):
    """A result with the right job id, attempt and worker but a wrong token is rejected;
    the tree and the jobs stay as they were, the real result is applied later."""
    c = coordinator(lease_s={"kin": 60.0})
    run_id = submit_run(c.engine, paper_file("scenario1"), iterations=2, depth=1, seed=0)
    client = open_client(c.listen)
    try:
        with _pool(c, "sleep:1.5"):
            wait_for(lambda: _leased(c, run_id) is not None, 20, step=lambda: c.step(0.05))
            job = _leased(c, run_id)
            before = _tree(c, run_id)
            forged = forged_kin(job.id, job.worker, "f" * 32, attempt=job.attempts)
            client.put(c.keys.results, forged.encode())
            wait_for(
                lambda: c.scheduler.stats["rejected_wrong_token"] == 1,
                10,
                step=lambda: c.step(0.01),
            )
            assert _tree(c, run_id) == before and c.scheduler.jobs[job.id].status == "leased"
            wait_for(lambda: run_id in c.scheduler.finished, 30, step=lambda: c.step(0.05))
    finally:
        client.close()
    rows, _ = _tree(c, run_id)
    assert len(rows) == 3 and all(status != "forged" for _, status, _, _ in rows)
    with c.engine.begin() as conn:
        assert all(r["kin_status"] == "instant" for r in store.run_nodes(conn, run_id)[1:])


def test_stale_job_failed_changes_nothing(coordinator):
    """A JobFailed for an earlier attempt, or from another worker, even with the lease's
    token, neither requeues nor fails the job (max_attempts 1) held by a healthy worker."""
    c = coordinator(lease_s={"kin": 60.0}, max_attempts=1)
    run_id = submit_run(c.engine, paper_file("scenario1"), iterations=1, depth=1, seed=0)
    client = open_client(c.listen)
    try:
        with _pool(c, "sleep:1.5"):
            wait_for(lambda: _leased(c, run_id) is not None, 20, step=lambda: c.step(0.05))
            job = _leased(c, run_id)
            for attempt, worker in (
                (job.attempts - 1, job.worker),
                (job.attempts, "other-w"),
            ):
                stale = JobFailed(
                    job_id=job.id,
                    attempt=attempt,
                    worker=worker,
                    error="stale",
                    elapsed_s=0.0,
                    token=job.token,
                )
                client.put(c.keys.results, stale.encode())
            wait_for(
                lambda: c.scheduler.stats["rejected_results"] == 2, 10, step=lambda: c.step(0.01)
            )
            assert c.scheduler.stats["rejected_wrong_attempt"] == 1
            assert c.scheduler.stats["rejected_wrong_worker"] == 1
            assert c.scheduler.jobs[job.id].status == "leased"
            wait_for(lambda: run_id in c.scheduler.finished, 30, step=lambda: c.step(0.05))
    finally:
        client.close()
    with c.engine.begin() as conn:
        (row,) = conn.execute(store.jobs.select().where(store.jobs.c.run_id == run_id)).mappings()
    assert row["status"] == "done" and row["attempts"] == 1 and row["error"] is None
    assert c.scheduler.stats["requeued"] == 0 and c.scheduler.stats["failed"] == 0


def test_ready_without_liveliness_gets_no_job(coordinator):
    """Credits from an id that holds no liveliness token are counted and never leased a job."""
    c = coordinator()
    run_id = submit_run(c.engine, paper_file("scenario1"), iterations=4, depth=2, seed=0)
    client = open_client(c.listen)
    try:
        ghost = Ready(worker="ghost", kind="any", host="h", pid=1, bad_messages=0).encode()
        for _ in range(20):
            client.put(c.keys.ready, ghost)
        wait_for(lambda: c.scheduler.stats["ready_not_live"] >= 20, 10, step=lambda: c.step(0.01))
        with c.engine.begin() as conn:
            assert store.active_jobs(conn, run_id) == []  # nobody idle: nothing selected
        assert "ghost" not in c.scheduler.workers and c.scheduler.stats["leased"] == 0
        with _pool(c, "instant"):
            wait_for(lambda: run_id in c.scheduler.finished, 30, step=lambda: c.step(0.05))
    finally:
        client.close()
    with c.engine.begin() as conn:
        workers = {r["worker"] for r in conn.execute(store.jobs.select()).mappings()}
    assert "ghost" not in workers


def test_one_ready_ahead_of_its_liveliness_token_is_not_warned(coordinator, caplog):
    """A single credit from an id without a token (a starting worker's first ready can
    overtake its token) is counted silently; the third from the same id is warned."""
    c = coordinator()
    client = open_client(c.listen)
    try:
        early = Ready(worker="early", kind="any", host="h", pid=1, bad_messages=0).encode()
        with caplog.at_level("WARNING", logger="locoman.scheduler"):
            client.put(c.keys.ready, early)
            wait_for(
                lambda: c.scheduler.stats["ready_not_live"] >= 1, 10, step=lambda: c.step(0.01)
            )
            assert "liveliness" not in caplog.text
            for _ in range(2):
                client.put(c.keys.ready, early)
            wait_for(
                lambda: c.scheduler.stats["ready_not_live"] >= 3, 10, step=lambda: c.step(0.01)
            )
        assert "ignored 3 readies from early" in caplog.text
    finally:
        client.close()
