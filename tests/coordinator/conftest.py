"""Fixtures of the coordinator tests: a store, a fake job completion, a loopback cluster."""

from __future__ import annotations

import hashlib
import time

import numpy as np
import pytest

from common.transport import free_local_endpoint
from coordinator import store
from coordinator.mcts import Search
from coordinator.service import Coordinator, submit_run


def pseudo(prefix: str) -> tuple[bool, float]:
    """Deterministic fake of problem (8): (feasible, J_kin) from the prefix text."""
    h = int(hashlib.sha256(prefix.encode()).hexdigest()[:8], 16)
    return h % 4 != 0, 0.1 + (h % 800) / 1000


def fake_configs(prefix: str) -> tuple:
    return tuple((np.zeros(3), np.array([0, 0, 0, 0, 0, 0, 1.0])) for _ in prefix.split(";"))


def complete_kin(engine, search: Search, job_id: int) -> None:
    """Fake worker: finish one kin job and record it in the search."""
    with engine.begin() as conn:
        job = conn.execute(store.jobs.select().where(store.jobs.c.id == job_id)).mappings().one()
        assert store.finish_job(conn, job_id, "done", solve_time_s=0.0)
        feasible, j_kin = pseudo(job["prefix"])
        search.record_kin(conn, dict(job), feasible, j_kin, fake_configs(job["prefix"]), {})
        for to_id in search.new_jobs:  # fake TO worker: converge with J_res = 0.01
            to_job = conn.execute(store.jobs.select().where(store.jobs.c.id == to_id))
            assert store.finish_job(conn, to_id, "done")
            search.record_to(conn, dict(to_job.mappings().one()), True, 0.01, 10.0)
        search.new_jobs.clear()


def select(engine, search: Search):
    with engine.begin() as conn:
        return search.select(conn)


def new_search(engine, iterations=50, depth=3, seed=0) -> Search:
    run_id = submit_run(engine, "scenario1", iterations=iterations, depth=depth, seed=seed)
    with engine.begin() as conn:
        return Search.load(conn, run_id)


def drive(engine, search: Search, parallel: int = 1, rng=None) -> None:
    """Run the search to its end with ``parallel`` expansions in flight (fake workers)."""
    pending: list[int] = []
    while True:
        while len(pending) < parallel:
            exp = select(engine, search)
            if exp is None:
                break
            pending.append(exp.job_id)
        if not pending:
            return
        k = int(rng.integers(len(pending))) if rng is not None else 0
        complete_kin(engine, search, pending.pop(k))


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
