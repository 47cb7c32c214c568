"""One coordinator per database, with real processes: refusal, takeover, `run` beside it."""

from __future__ import annotations

import signal

from locoman.common.transport import free_local_endpoint
from tests.e2e.cluster import Proc, invariants, lease_row, locoman, progress, wait_until


def _db_state(db):
    from tests.e2e.cluster import read

    def counts(conn):
        return {
            t: conn.exec_driver_sql(f"SELECT count(*) FROM {t}").scalar()
            for t in ("runs", "nodes", "jobs", "solutions")
        }

    return read(db, counts)


def test_second_coordinator_and_run_are_refused_naming_the_holder(tmp_path):
    """Beside a live coordinator, a second one and `locoman run` exit 2 in one line naming
    it, and the database's rows stay as they were."""
    db = str(tmp_path / "own.db")
    first = Proc("coordinator", "--db", db, "--listen", free_local_endpoint(), "--cluster", "o1")
    try:
        line = first.wait_line(r"coordinator \w+: db ")
        holder = line.split()[1].rstrip(":")
        queued = locoman("submit", "scenario1", "--iterations", "5", "--db", db)
        assert queued.returncode == 0, queued.stderr
        run_id = int(queued.stdout)
        wait_until(lambda: progress(db, run_id)["status"] == "running", 20, "run picked up")
        before = _db_state(db)  # no workers: nothing changes from here on but the lease
        second = locoman("coordinator", "--db", db, "--listen", free_local_endpoint())
        embedded = locoman("run", "scenario1", "--db", db, "--solver", "instant", "--workers", "1")
        for out in (second, embedded):
            assert out.returncode == 2, out.stderr
            assert out.stderr.count("\n") == 1 and "Traceback" not in out.stderr
            assert holder in out.stderr and f"pid {first.p.pid}" in out.stderr
        assert _db_state(db) == before
    finally:
        assert first.stop() == 0, first.stderr
    assert lease_row(db)["released_at"] is not None


def test_killed_coordinator_is_taken_over_at_once_and_the_run_completes(tmp_path):
    """SIGKILL the coordinator mid-run: a restart on the same host takes its lease at once
    (its pid no longer runs, however fresh the heartbeat; --db-lease 60), logs whose it
    was, and finishes the run."""
    db, ep = str(tmp_path / "take.db"), free_local_endpoint()
    common = ("--db", db, "--listen", ep, "--cluster", "o2", "--db-lease", "60")
    first = Proc("coordinator", *common)
    workers = Proc(
        "worker", "--count", "2", "--connect", ep, "--cluster", "o2", "--solver", "sleep:0.05"
    )
    second = None
    try:
        holder = first.wait_line(r"coordinator \w+: db ").split()[1].rstrip(":")
        out = locoman("submit", "scenario1", "--iterations", "30", "--seed", "4", "--db", db)
        run_id = int(out.stdout)
        wait_until(lambda: progress(db, run_id)["iterations"] >= 5, 60, "5 iterations")
        pid = first.p.pid
        first.p.send_signal(signal.SIGKILL)
        first.p.wait(10)
        assert lease_row(db)["released_at"] is None  # the kill left the lease held
        second = Proc("coordinator", *common)
        line = second.wait_line(r"coordinator \w+: db |error: ")
        assert not line.startswith("error: "), line
        second.wait_line(
            rf"took over the lease of coordinator {holder} .*: pid {pid} no longer runs on this host"
        )
        wait_until(lambda: progress(db, run_id)["status"] == "done", 90, "run done")
    finally:
        for p in (workers, second, first):
            if p is not None:
                p.stop()
    rows = invariants(db, run_id)
    assert progress(db, run_id)["iterations"] == 30 and len(rows) == 31


def test_run_advances_only_its_own_run(tmp_path):
    """`run` on a database with an interrupted run (running, leased jobs) finishes its own
    run and leaves the other one exactly as it was."""
    from locoman.common.transport import free_local_endpoint as ep
    from locoman.coordinator.queue.runner import run_embedded
    from locoman.coordinator.queue.service import Coordinator, submit_run
    from locoman.workers.pool import Pool
    from locoman.workers.service import WorkerConfig
    from tests.coordinator.conftest import wait_for
    from tests.e2e.cluster import read

    db = tmp_path / "two.db"
    c = Coordinator(db, ep(), "old").open()
    old = submit_run(c.engine, "scenario1", iterations=30, seed=2)
    c.pickup()
    with Pool(WorkerConfig(connect=c.listen, cluster="old", solver="sleep:0.05"), 2):
        wait_for(lambda: c.scheduler.runs[old].iterations >= 5, 30, step=lambda: c.step(0.05))
    c.session.close()  # abrupt: leased jobs stay leased, the lease is released below
    c.session = None
    c.close()

    def snapshot(conn):
        q = conn.exec_driver_sql
        return (
            q(f"SELECT status, iterations_done, rng_state FROM runs WHERE id = {old}").all(),
            q(f"SELECT id, visits, cost_sum, next_successor FROM nodes WHERE run_id = {old}").all(),
            q(f"SELECT id, status, attempts, worker FROM jobs WHERE run_id = {old}").all(),
        )

    before = read(db, snapshot)
    assert before[0][0][0] == "running" and any(j[1] == "leased" for j in before[2])
    summary = run_embedded(
        "scenario1", iterations=8, workers=1, db=db, solver="instant", timeout_s=60
    )
    assert summary["run_id"] != old and summary["iterations"] == 8
    assert read(db, snapshot) == before
    invariants(db, summary["run_id"])
