"""The workers a coordinator knows: liveliness decides who exists, the table shows them.

A worker exists for the coordinator only while its liveliness token
``locoman/<c>/workers/<kind>/<id>`` is live: the token's PUT makes it join (logged), its
DELETE makes it leave (logged; its job is requeued by the scheduler). A ``Ready`` from
an id without a live token is not a pull credit (the scheduler counts and drops it). The
token's kind is the worker's kind; ``Ready`` adds its host, pid and the number of bad
messages it dropped.

The ``workers`` table mirrors this for ``locoman workers``: one row per worker id seen
by the current coordinator (``status`` live/gone, ``current_job``, ``jobs_done``,
``jobs_failed``, ``bad_messages``). A coordinator marks every row ``gone`` when it
starts (the liveliness history then re-adds the live ones). The writes
(``coordinator.store.worker_rows``) go into the caller's transaction.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

from sqlalchemy import Connection

from locoman.common.messages import Ready
from locoman.coordinator.store import worker_rows

log = logging.getLogger("locoman.coordinator")
LAST_SEEN_PERIOD_S = 10.0


@dataclass
class WorkerState:
    """What the coordinator believes about one live worker."""

    id: str
    kind: str
    idle: bool = False
    job_id: int | None = None
    host: str | None = None
    pid: int | None = None
    bad_messages: int = 0
    jobs_done: int = 0
    last_seen_written: float = 0.0
    scenarios: set[str] = field(default_factory=set)  # digests it was sent and holds


class Registry:
    """Live workers by id, mirrored in the ``workers`` table."""

    def __init__(self) -> None:
        self.workers: dict[str, WorkerState] = {}

    def get(self, worker_id: str) -> WorkerState | None:
        return self.workers.get(worker_id)

    def values(self):
        return self.workers.values()

    def reset(self, conn: Connection) -> None:
        """Coordinator start: rows of an earlier coordinator's workers are not live now."""
        worker_rows.mark_all_gone(conn)

    def join(self, conn: Connection, kind: str, worker_id: str) -> WorkerState | None:
        """Liveliness PUT; None if the worker was already live."""
        if worker_id in self.workers:
            return None
        worker = self.workers[worker_id] = WorkerState(worker_id, kind)
        worker_rows.joined(conn, worker_id, kind, time.time())
        log.info("worker %s (%s) joined", worker_id, kind)
        return worker

    def leave(self, conn: Connection, worker_id: str) -> WorkerState | None:
        """Liveliness DELETE; the worker's state (its job, if any) or None if unknown."""
        worker = self.workers.pop(worker_id, None)
        if worker is None:
            return None
        worker_rows.left(conn, worker_id, time.time())
        job = f", its job {worker.job_id} goes back to the queue" if worker.job_id else ""
        log.info(
            "worker %s (%s) left after %d jobs%s", worker_id, worker.kind, worker.jobs_done, job
        )
        return worker

    def ready(self, conn_factory, msg: Ready) -> WorkerState | None:
        """A credit from a live worker updates what we know of it; None if not live."""
        worker = self.workers.get(msg.worker)
        if worker is None:
            return None
        now = time.time()
        moved = (worker.host, worker.pid) != (msg.host, msg.pid)
        counted = worker.bad_messages != msg.bad_messages
        since = now - worker.last_seen_written
        # a flood of credits (spoofed or not) costs at most one write a second per worker
        if (moved or counted) and since >= 1.0 or since >= LAST_SEEN_PERIOD_S:
            worker.host, worker.pid, worker.bad_messages = msg.host, msg.pid, msg.bad_messages
            worker.last_seen_written = now
            with conn_factory() as conn:
                worker_rows.seen(conn, worker.id, msg.host, msg.pid, msg.bad_messages, now)
        return worker

    def leased(self, conn: Connection, worker: WorkerState, job_id: int) -> None:
        worker.idle, worker.job_id = False, job_id
        worker_rows.current_job(conn, worker.id, job_id)

    def finished(self, conn: Connection, worker_id: str, failed: bool) -> None:
        """The worker's job ended (result applied or failure recorded)."""
        worker = self.workers.get(worker_id)
        if worker is not None:
            worker.job_id, worker.idle = None, True
            worker.jobs_done += 1
        worker_rows.job_ended(conn, worker_id, failed)

    def released(self, conn: Connection, job_id: int) -> None:
        """A job was taken back (requeued or failed for good): nobody holds it now."""
        for worker in self.workers.values():
            if worker.job_id == job_id:
                worker.job_id = None
                worker_rows.current_job(conn, worker.id, None)
