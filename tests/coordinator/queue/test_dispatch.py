"""Dispatch's selections: a run whose tree found nothing to expand is not asked again
until it records a result (a real SQLite store, an in-memory publisher)."""

from __future__ import annotations

import time
from collections import Counter
from contextlib import contextmanager

from locoman.common.transport import Keys
from locoman.coordinator.queue.dispatch import Dispatch
from locoman.coordinator.queue.registry import Registry
from locoman.coordinator.queue.scheduler import DEFAULT_LEASE_S
from tests.coordinator.conftest import complete_kin, new_run


class Sent:
    """The publisher: what would have gone out on Zenoh."""

    def __init__(self) -> None:
        self.keys: list[str] = []

    def put(self, key: str, payload: bytes) -> None:
        self.keys.append(key)


def _dispatch(engine, run, workers: int):
    transactions = Counter()

    @contextmanager
    def begin():
        transactions["n"] += 1
        with engine.begin() as conn:
            yield conn

    registry, sent, jobs = Registry(), Sent(), {}
    with engine.begin() as conn:
        for k in range(workers):
            registry.join(conn, "kin", f"w{k}").idle = True
    d = Dispatch(
        jobs=jobs,
        runs={run.run_id: run},
        owner_of=lambda job: run,
        registry=registry,
        begin=begin,
        session=sent,
        keys=Keys("t"),
        lease_s=DEFAULT_LEASE_S,
        clock=time.time,
        stats=Counter(),
        fail_for_good=lambda *args: None,
    )
    return d, sent, jobs, transactions


def test_a_run_at_its_cap_costs_no_selection_until_a_result(engine):
    """Five idle workers, a run capped at two expansions in flight: two jobs go out, one
    selection finds nothing, and later rounds make no selection and open no transaction
    until a kin result is recorded; then the next selection leases a job again."""
    run = new_run(engine, iterations=50)
    run.search.in_flight_cap = 2
    d, sent, jobs, transactions = _dispatch(engine, run, workers=5)
    d.dispatch()
    assert len(sent.keys) == 2 and run.search.in_flight == 2
    opened = transactions["n"]
    for _ in range(20):
        d.dispatch()
    assert transactions["n"] == opened and len(sent.keys) == 2
    assert d.stats["selections_skipped"] >= 20 * 3
    done = min(jobs)
    complete_kin(engine, run, done)
    jobs.pop(done)
    d.dispatch()
    assert len(sent.keys) == 3 and run.search.in_flight == 2
