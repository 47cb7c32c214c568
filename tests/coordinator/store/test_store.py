"""The store: pragmas, idempotent results, read-only queries."""

from __future__ import annotations

import pytest

from locoman.common.errors import StoreError
from locoman.coordinator import reports, store
from tests.coordinator.conftest import new_run, select


def test_sqlite_pragmas(engine):
    """The writer runs in WAL mode with synchronous=NORMAL."""
    with engine.connect() as conn:
        assert conn.exec_driver_sql("PRAGMA journal_mode").scalar() == "wal"
        assert conn.exec_driver_sql("PRAGMA synchronous").scalar() == 1


def test_duplicate_result_changes_nothing(engine):
    """A job leaves queued/leased once; a repeated finish or solution insert is a no-op."""
    run = new_run(engine, iterations=5)
    job_id = select(engine, run).id
    with engine.begin() as conn:
        assert store.lease_job(conn, job_id, "w", 1e12)
        assert not store.lease_job(conn, job_id, "w2", 1e12)
        assert store.finish_job(conn, job_id, "done", solve_time_s=1.0)
        before = store.active_jobs(conn)
        assert not store.finish_job(conn, job_id, "failed", error="late")
        row = dict(
            run_id=run.run_id,
            node_id=run.search.root.id,
            job_id=job_id,
            validated=True,
            valid=True,
            j_res=0.0,
            j_jerk=0.0,
            durations="[1.0]",
            residuals="{}",
        )
        assert store.insert_solution(conn, **row)
        assert not store.insert_solution(conn, **{**row, "validated": False})
        job = conn.execute(store.jobs.select().where(store.jobs.c.id == job_id)).mappings()
        assert dict(job.one())["status"] == "done"
        assert store.active_jobs(conn) == before
        sols = conn.execute(store.solutions.select()).mappings().all()
    assert len(sols) == 1 and sols[0]["validated"]


def test_query_is_read_only(engine, tmp_path):
    """`locoman query` reads, and refuses any statement that would write."""
    new_run(engine, iterations=5)
    db = str(tmp_path / "t.db")
    cols, rows = reports.readonly_query(db, "SELECT count(*) AS n FROM nodes")
    assert cols == ["n"] and rows == [(1,)]
    for sql in (
        "DELETE FROM nodes",
        "update runs set seed = 1",
        "DROP TABLE runs",
        "PRAGMA journal_mode = DELETE",
    ):
        with pytest.raises(StoreError, match="refused"):
            reports.readonly_query(db, sql)
    with pytest.raises(StoreError, match="read-only"):
        reports.readonly_query(db, "WITH x AS (SELECT 1) DELETE FROM nodes")
    with engine.connect() as conn:
        assert conn.exec_driver_sql("SELECT count(*) FROM nodes").scalar() == 1
    with pytest.raises(StoreError, match="no database"):
        reports.readonly_query(str(tmp_path / "missing.db"), "SELECT 1")


def test_readers_accept_a_database_from_before_the_lease(tmp_path):
    """`status`/`workers` read a database that has no lease and workers tables yet."""
    from locoman.coordinator.queue.service import submit_run

    db = tmp_path / "old.db"
    engine = store.open_store(db)
    submit_run(engine, "scenario1", iterations=3)
    with engine.begin() as conn:
        conn.exec_driver_sql("DROP TABLE lease")
        conn.exec_driver_sql("DROP TABLE workers")
    engine.dispose()
    reader = store.open_reader(db)
    with reader.connect() as conn:
        assert reports.coordinator_status(conn) is None
        assert reports.worker_list(conn, include_gone=True) == []
        assert reports.progress(conn, 1)["status"] == "queued"
    reader.dispose()
