"""Fixtures of the coordinator tests: a store, a fake job completion, a loopback cluster."""

from __future__ import annotations

import time

import pytest

from locoman.common.transport import free_local_endpoint
from locoman.coordinator import store
from locoman.coordinator.owners.run import RunRecorder
from locoman.coordinator.queue.service import Coordinator, submit_run
from locoman.workers.scenarios import w_jerk
from tests.coordinator.fakes import kin_result, to_result
from tests.paper import paper_file


def complete_kin(engine, run: RunRecorder, job_id: int) -> None:
    """Fake worker: finish one kin job (and any TO job it queues) and record it."""
    with engine.begin() as conn:
        job = store.get_job(conn, job_id)
        assert store.finish_job(conn, job_id, "done", solve_time_s=0.0)
        for to_job in run.kin_done(conn, job, kin_result(job.prefix)):
            assert store.finish_job(conn, to_job.id, "done")
            run.to_done(conn, to_job, to_result(w_jerk(run.scenario)))


def record_root_to(engine, run: RunRecorder, result) -> dict:
    """Fake worker: record ``result`` as a TO result of the root's node (the first job's)
    and return the ``solutions`` row it wrote."""
    job = select(engine, run)
    with engine.begin() as conn:
        store.finish_job(conn, job.id, "done")
        to = store.insert_job(conn, run.run_id, job.node_id, "to", job.prefix)
        run.search.to_pending += 1
        run.to_done(conn, to, result)
        (sol,) = conn.execute(store.solutions.select()).mappings().all()
    return dict(sol)


def select(engine, run: RunRecorder) -> dict | None:
    with engine.begin() as conn:
        return run.choose(conn)


def new_run(engine, iterations=50, depth=3, seed=0) -> RunRecorder:
    run_id = submit_run(
        engine, paper_file("scenario1"), iterations=iterations, depth=depth, seed=seed
    )
    with engine.begin() as conn:
        return RunRecorder.load(conn, run_id)


def drive(engine, run: RunRecorder, parallel: int = 1, rng=None) -> None:
    """Run the search to its end with ``parallel`` expansions in flight (fake workers)."""
    pending: list[int] = []
    while True:
        while len(pending) < parallel:
            job = select(engine, run)
            if job is None:
                break
            pending.append(job.id)
        if not pending:
            return
        k = int(rng.integers(len(pending))) if rng is not None else 0
        complete_kin(engine, run, pending.pop(k))


@pytest.fixture
def engine(tmp_path):
    eng = store.open_store(tmp_path / "t.db")
    yield eng
    eng.dispose()


def wait_for(predicate, timeout=20.0, step=None):
    """Step ``step()`` (or sleep) until ``predicate()`` holds; fail after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError("condition not reached in time")
        if step is not None:
            step()
        else:
            time.sleep(0.05)


@pytest.fixture
def coordinator(tmp_path):
    """A real coordinator (router on a free loopback port, SQLite file), closed after."""
    created = []

    def make(lease_s=None, max_attempts=3, db=None, listen=None):
        c = Coordinator(
            db or tmp_path / "c.db",
            listen or free_local_endpoint(),
            cluster=f"t{len(created)}",
            lease_s=lease_s,
            max_attempts=max_attempts,
            pickup_s=0.1,
        )
        created.append(c.open())
        return c

    yield make
    for c in created:
        c.close()
