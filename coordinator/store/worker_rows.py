"""The ``workers`` rows: what ``locoman workers`` shows of the workers a coordinator knows.

One row per worker id seen by the current coordinator (``status`` live/gone,
``current_job``, ``jobs_done``, ``jobs_failed``, ``bad_messages``);
``coordinator.queue.registry`` decides who is live and writes here in the caller's
transaction.
"""

from __future__ import annotations

import time

from sqlalchemy import Connection, bindparam, delete, insert, update

from locoman.common.statuses import WorkerStatus
from locoman.coordinator.store.prepared import Prepared, update_by
from locoman.coordinator.store.schema import workers as table


def mark_all_gone(conn: Connection) -> None:
    """Coordinator start: rows of an earlier coordinator's workers are not live now."""
    conn.execute(
        update(table)
        .where(table.c.status == WorkerStatus.LIVE)
        .values(status=WorkerStatus.GONE, current_job=None, left_at=time.time())
    )


def joined(conn: Connection, worker_id: str, kind: str, now: float) -> None:
    """A fresh live row for ``worker_id`` (an earlier one of the same id is replaced)."""
    conn.execute(delete(table).where(table.c.id == worker_id))
    conn.execute(
        insert(table).values(
            id=worker_id,
            kind=kind,
            status=WorkerStatus.LIVE,
            jobs_done=0,
            jobs_failed=0,
            bad_messages=0,
            joined_at=now,
            last_seen=now,
        )
    )


def left(conn: Connection, worker_id: str, now: float) -> None:
    conn.execute(
        update(table)
        .where(table.c.id == worker_id)
        .values(status=WorkerStatus.GONE, current_job=None, left_at=now, last_seen=now)
    )


def seen(conn: Connection, worker_id: str, host: str, pid: int, bad: int, now: float) -> None:
    """What a credit told: where the worker runs and how many messages it dropped."""
    conn.execute(
        update(table)
        .where(table.c.id == worker_id)
        .values(host=host, pid=pid, bad_messages=bad, last_seen=now)
    )


def current_job(conn: Connection, worker_id: str, job_id: int | None) -> None:
    update_by(conn, table, "id", worker_id, current_job=job_id)


_JOB_ENDED = {
    failed: Prepared(
        update(table)
        .where(table.c.id == bindparam("worker"))
        .values({column: column + 1, "current_job": None, "last_seen": bindparam("now")})
    )
    for failed, column in ((False, table.c.jobs_done), (True, table.c.jobs_failed))
}


def job_ended(conn: Connection, worker_id: str, failed: bool) -> None:
    """One more job done (or failed) by ``worker_id``; it holds none now."""
    _JOB_ENDED[failed].run(conn, worker=worker_id, now=time.time())
