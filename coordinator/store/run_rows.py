"""The ``runs`` rows: a submitted search, its counters and how it ended."""

from __future__ import annotations

import functools
import time
from typing import Any

from sqlalchemy import Connection, insert, or_, select

from locoman.common.errors import StoreError
from locoman.common.statuses import RunStatus
from locoman.coordinator.store.job_rows import fail_jobs
from locoman.coordinator.store.prepared import Prepared, update_by
from locoman.coordinator.store.schema import jobs, runs


def insert_run(
    conn: Connection,
    scenario: str,
    scenario_text: str,
    iterations: int,
    depth: int,
    beta: float,
    seed: int,
    use_cache: bool = True,
    simulate: bool = False,
) -> int:
    """A ``queued`` run; the coordinator picks it up (``locoman submit`` writes this row).
    ``use_cache`` False (``--no-cache``): the run neither reads nor writes ``result_cache``;
    ``simulate`` (``--simulate``): every validated solution gets a sim job."""
    row = conn.execute(
        insert(runs)
        .values(
            scenario=scenario,
            scenario_text=scenario_text,
            iterations=iterations,
            depth=depth,
            beta=beta,
            seed=seed,
            use_cache=use_cache,
            simulate=simulate,
            status=RunStatus.QUEUED,
            created_at=time.time(),
        )
        .returning(runs.c.id)
    )
    return int(row.scalar_one())


def get_run(conn: Connection, run_id: int) -> dict:
    row = conn.execute(select(runs).where(runs.c.id == run_id)).mappings().first()
    if row is None:
        raise StoreError(f"unknown run {run_id}")
    return dict(row)


@functools.cache
def _run_ids(status: tuple[str, ...]) -> Prepared:
    return Prepared(
        select(runs.c.id).where(or_(*(runs.c.status == s for s in status))).order_by(runs.c.id)
    )


def run_ids(conn: Connection, status: tuple[str, ...]) -> list[int]:
    """The ids of the runs in one of ``status`` (the coordinator asks every ``pickup_s``)."""
    if not status:
        return []
    return [r[0] for r in _run_ids(tuple(status)).run(conn)]


def update_run(conn: Connection, run_id: int, **values: Any) -> None:
    update_by(conn, runs, "id", run_id, **values)


def fail_run(conn: Connection, run_id: int, reason: str) -> None:
    """A run that cannot start (or go on): ``failed`` with its reason, its jobs closed."""
    update_run(conn, run_id, status=RunStatus.FAILED, reason=reason, finished_at=time.time())
    fail_jobs(conn, reason, jobs.c.run_id == run_id)
