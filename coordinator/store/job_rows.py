"""The ``jobs`` rows and ``JobRow``, the one type a job has in the coordinator.

A job leaves ``queued``/``leased`` exactly once (a conditional UPDATE), so a duplicate or
late result finds nothing to finish. ``JobRow`` is a frozen copy of a row: the
scheduler keeps one per active job and replaces it when the lease changes it
(``dataclasses.replace``), so nobody sees a job half changed. The writes of every job
(insert, lease, finish, child) are prepared statements (``coordinator.store.prepared``).
"""

from __future__ import annotations

import dataclasses
import functools
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from sqlalchemy import ColumnElement, Connection, bindparam, or_, select, update

from locoman.common.errors import StoreError
from locoman.common.statuses import ACTIVE_JOB, JobStatus
from locoman.coordinator.store.prepared import Prepared, insert_all, update_by
from locoman.coordinator.store.schema import jobs

ACTIVE = ACTIVE_JOB
# ``status IN ACTIVE`` as equalities: a prepared statement has no expanding IN
_IS_ACTIVE = or_(*(jobs.c.status == status for status in ACTIVE))


@dataclass(frozen=True)
class JobRow:
    """One ``jobs`` row; ``token`` and ``sent_text`` are the open lease's, kept in memory
    only (the lease's secret, and whether its ``Job`` carried the scenario text). Its
    owner is the run's search, or the audit of ``audit_id``."""

    id: int
    run_id: int
    node_id: int
    kind: str
    prefix: str
    status: str
    attempts: int
    created_at: float
    worker: str | None = None
    lease_until: float | None = None
    leased_at: float | None = None
    finished_at: float | None = None
    solve_time_s: float | None = None
    child_id: int | None = None
    error: str | None = None
    cached: bool = False
    audit_id: int | None = None
    guess_id: int | None = None
    solution_id: int | None = None
    token: str | None = None
    sent_text: bool = False

    @classmethod
    def from_row(cls, row: Mapping[str, Any]) -> JobRow:
        return cls(**{name: row[name] for name in _COLUMNS})

    def replace(self, **changes: Any) -> JobRow:
        return dataclasses.replace(self, **changes)


_COLUMNS = tuple(c.name for c in jobs.c)


def insert_job(
    conn: Connection,
    run_id: int,
    node_id: int,
    kind: str,
    prefix: str,
    audit_id: int | None = None,
    guess_id: int | None = None,
    solution_id: int | None = None,
) -> JobRow:
    """A ``queued`` job (of a pruning audit with ``audit_id``; a TO retry seeded with the
    solution ``guess_id``; a sim job rolling out the solution ``solution_id``); returns
    its row."""
    now = time.time()
    values = dict(
        run_id=run_id,
        node_id=node_id,
        kind=str(kind),
        prefix=prefix,
        audit_id=audit_id,
        guess_id=guess_id,
        solution_id=solution_id,
        status=str(JobStatus.QUEUED),
        attempts=0,
        created_at=now,
    )
    job_id = insert_all(conn, jobs, values)
    return JobRow(id=job_id, **values)


def get_job(conn: Connection, job_id: int) -> JobRow:
    row = conn.execute(select(jobs).where(jobs.c.id == job_id)).mappings().first()
    if row is None:
        raise StoreError(f"unknown job {job_id}")
    return JobRow.from_row(row)


_LEASE = Prepared(
    update(jobs)
    .where(jobs.c.id == bindparam("job_id"), jobs.c.status == JobStatus.QUEUED)
    .values(
        status=JobStatus.LEASED,
        attempts=jobs.c.attempts + 1,
        worker=bindparam("worker"),
        lease_until=bindparam("lease_until"),
        leased_at=bindparam("leased_at"),
    )
)


def lease_job(conn: Connection, job_id: int, worker: str, lease_until: float) -> bool:
    """queued -> leased to ``worker`` (attempts + 1); False if the job was not queued."""
    res = _LEASE.run(
        conn, job_id=job_id, worker=worker, lease_until=lease_until, leased_at=time.time()
    )
    return res.rowcount == 1


def requeue_job(conn: Connection, job_id: int, error: str | None) -> bool:
    """leased -> queued again (a lost lease or a failed attempt with retries left)."""
    res = conn.execute(
        update(jobs)
        .where(jobs.c.id == job_id, jobs.c.status.in_(ACTIVE))
        .values(status=JobStatus.QUEUED, worker=None, lease_until=None, error=error)
    )
    return res.rowcount == 1


def finish_job(
    conn: Connection,
    job_id: int,
    status: str,
    solve_time_s: float | None = None,
    error: str | None = None,
    child_id: int | None = None,
    cached: bool = False,
) -> bool:
    """Active -> ``done``/``failed`` exactly once: False for a duplicate or late result.
    ``cached``: done from ``result_cache`` (``coordinator.store.cache``), never sent to a
    worker."""
    values: dict[str, Any] = {"status": status, "finished_at": time.time(), "lease_until": None}
    if cached:
        values["cached"] = True
    if solve_time_s is not None:
        values["solve_time_s"] = solve_time_s
    if error is not None:
        values["error"] = error
    if child_id is not None:
        values["child_id"] = child_id
    names = tuple(sorted(values))
    params = {f"v_{name}": values[name] for name in names}
    return _finisher(names).run(conn, job_id=job_id, **params).rowcount == 1


@functools.cache
def _finisher(names: tuple[str, ...]) -> Prepared:
    """``finish_job``'s UPDATE setting the columns ``names``."""
    return Prepared(
        update(jobs)
        .where(jobs.c.id == bindparam("job_id"), _IS_ACTIVE)
        .values({name: bindparam(f"v_{name}") for name in names})
    )


def set_job_child(conn: Connection, job_id: int, child_id: int) -> None:
    update_by(conn, jobs, "id", job_id, child_id=child_id)


def active_jobs(
    conn: Connection, run_id: int | None = None, audit_id: int | None = None
) -> list[JobRow]:
    """Queued and leased jobs: all, a run's own (its search, no audit's), or an audit's."""
    stmt = select(jobs).where(jobs.c.status.in_(ACTIVE)).order_by(jobs.c.id)
    if run_id is not None:
        stmt = stmt.where(jobs.c.run_id == run_id, jobs.c.audit_id.is_(None))
    if audit_id is not None:
        stmt = stmt.where(jobs.c.audit_id == audit_id)
    return [JobRow.from_row(r) for r in conn.execute(stmt).mappings()]


def fail_jobs(conn: Connection, reason: str, which: ColumnElement[bool]) -> None:
    """Every open job matching ``which`` (a run's, an audit's) ``failed`` with ``reason``."""
    conn.execute(
        update(jobs)
        .where(which, jobs.c.status.in_(ACTIVE))
        .values(status=JobStatus.FAILED, error=reason, finished_at=time.time(), lease_until=None)
    )


def requeue_all_leased(conn: Connection) -> int:
    """Coordinator restart: every leased job goes back to queued (its worker is unknown)."""
    res = conn.execute(
        update(jobs)
        .where(jobs.c.status == JobStatus.LEASED)
        .values(
            status=JobStatus.QUEUED, worker=None, lease_until=None, error="coordinator restarted"
        )
    )
    return res.rowcount
