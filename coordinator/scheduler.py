"""The job queue over Zenoh: pull credits, per-worker keys, leases, retries, liveliness.

Zenoh has no competing consumers (DESIGN.md), so the coordinator chooses the worker:

1. A worker declares its liveliness token ``locoman/<c>/workers/<kind>/<id>`` and sends
   ``Ready`` (one pull credit) on ``locoman/<c>/ready`` when idle (again every second
   while idle, so a lost credit or a restarted coordinator costs nothing).
2. For an idle worker the scheduler leases a job in the DB (``queued -> leased``,
   ``attempts + 1``, ``lease_until``), commits, then publishes the ``Job`` on that
   worker's own key ``locoman/<c>/jobs/<id>``. TO jobs go first (to/any workers), then
   requeued kin jobs, then a new selection by the run's ``Search`` (round robin).
3. The result on ``locoman/<c>/results`` is recorded once: ``finish_job`` moves the job
   out of queued/leased exactly once, a duplicate or late result changes nothing.
4. A lease that expires or a liveliness DELETE puts the job back to ``queued``; a
   ``JobFailed`` does the same; after ``max_attempts`` attempts the job is ``failed``
   with its reason and the run goes on (a failed expansion, or the TO penalty).

Zenoh callbacks only push raw bytes onto a queue; all work happens in ``poll``.
"""

from __future__ import annotations

import logging
import queue
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from sqlalchemy import Engine

from common.errors import DecodeError
from common.messages import Job, JobFailed, KinResult, Ready, ToResult, decode
from common.transport import Keys
from coordinator import store
from coordinator.mcts import Search

log = logging.getLogger("locoman.scheduler")

DEFAULT_LEASE_S = {"kin": 120.0, "to": 1800.0}
DEFAULT_MAX_ATTEMPTS = 3
CAN_DO = {"kin": ("kin",), "to": ("to",), "any": ("to", "kin")}


@dataclass
class WorkerState:
    """What the coordinator believes about one worker."""

    id: str
    kind: str
    idle: bool = False
    job_id: int | None = None


class Scheduler:
    """Leases jobs of the registered ``Search`` runs to idle workers and records results."""

    def __init__(
        self,
        engine: Engine,
        session: Any,
        keys: Keys,
        *,
        lease_s: dict[str, float] | None = None,
        max_attempts: int = DEFAULT_MAX_ATTEMPTS,
        clock: Callable[[], float] = time.time,
    ) -> None:
        self.engine, self.session, self.keys = engine, session, keys
        self.lease_s = {**DEFAULT_LEASE_S, **(lease_s or {})}
        self.max_attempts = max_attempts
        self.clock = clock
        self.events: queue.SimpleQueue = queue.SimpleQueue()
        self.workers: dict[str, WorkerState] = {}
        self.searches: dict[int, Search] = {}
        self.jobs: dict[int, dict] = {}  # active (queued/leased) job rows
        self.stats: Counter = Counter()
        self.finished: list[int] = []
        self._subs: list[Any] = []
        self._rr = 0

    # ------------------------------------------------------------ zenoh side
    def start(self) -> None:
        """Declare the subscribers; callbacks only enqueue."""
        put = self.events.put
        self._subs = [
            self.session.declare_subscriber(
                self.keys.ready, lambda s: put(("msg", s.payload.to_bytes()))
            ),
            self.session.declare_subscriber(
                self.keys.results, lambda s: put(("msg", s.payload.to_bytes()))
            ),
            self.session.liveliness().declare_subscriber(
                self.keys.workers,
                lambda s: put(("live", str(s.kind), str(s.key_expr))),
                history=True,
            ),
        ]

    def stop(self) -> None:
        for sub in self._subs:
            try:
                sub.undeclare()
            except Exception:  # session may already be closed
                pass
        self._subs = []

    # ------------------------------------------------------------ runs
    def add_run(self, run_id: int) -> Search:
        """Start (or resume) a run: its tree and its active jobs come from the store."""
        with self.engine.begin() as conn:
            search = Search.load(conn, run_id)
            for job in store.active_jobs(conn, run_id):
                self.jobs[job["id"]] = job
        self.searches[run_id] = search
        return search

    # ------------------------------------------------------------ main step
    def poll(self, timeout: float = 0.05) -> int:
        """Handle every pending event (waiting up to ``timeout`` for the first), then
        expire leases, dispatch to idle workers and close finished runs."""
        handled = 0
        try:
            item = self.events.get(timeout=timeout) if timeout > 0 else self.events.get_nowait()
            while True:
                self._handle(item)
                handled += 1
                item = self.events.get_nowait()
        except queue.Empty:
            pass
        self.expire_leases()
        self.dispatch()
        self._close_finished()
        return handled

    def _handle(self, item: tuple) -> None:
        if item[0] == "live":
            self._on_liveliness(item[1].endswith("DELETE"), item[2])
            return
        try:
            msg = decode(item[1])
        except DecodeError as exc:
            self.stats["bad_messages"] += 1
            log.warning("dropped a bad wire message: %s", exc)
            return
        if isinstance(msg, Ready):
            self._on_ready(msg)
        elif isinstance(msg, KinResult | ToResult | JobFailed):
            self._on_result(msg)
        else:
            self.stats["bad_messages"] += 1
            log.warning("dropped a %s message on a coordinator key", msg.TYPE)

    # ------------------------------------------------------------ workers
    def _on_liveliness(self, deleted: bool, key: str) -> None:
        parsed = self.keys.parse_worker_token(key)
        if parsed is None:
            return
        kind, worker_id = parsed
        if not deleted:
            self.workers.setdefault(worker_id, WorkerState(worker_id, kind))
            return
        worker = self.workers.pop(worker_id, None)
        self.stats["workers_lost"] += 1
        if worker is not None and worker.job_id in self.jobs:
            with self.engine.begin() as conn:
                self._attempt_failed(
                    conn,
                    self.jobs[worker.job_id],
                    f"worker {worker_id} disappeared (liveliness lost)",
                )

    def _on_ready(self, msg: Ready) -> None:
        worker = self.workers.setdefault(msg.worker, WorkerState(msg.worker, msg.kind))
        if worker.job_id is None:  # a credit from a busy worker is stale: the lease decides
            worker.idle = True

    # ------------------------------------------------------------ results
    def _on_result(self, msg: KinResult | ToResult | JobFailed) -> None:
        worker = self.workers.get(msg.worker)
        if worker is not None and worker.job_id == msg.job_id:
            worker.job_id, worker.idle = None, True
        job = self.jobs.get(msg.job_id)
        if job is None:
            self.stats["ignored_results"] += 1
            return
        search = self.searches[job["run_id"]]
        with self.engine.begin() as conn:
            if isinstance(msg, JobFailed):
                self._attempt_failed(conn, job, msg.error)
                return
            expected = KinResult if job["kind"] == "kin" else ToResult
            if not isinstance(msg, expected):
                self._attempt_failed(conn, job, f"worker sent {msg.TYPE} for a {job['kind']} job")
                return
            if not store.finish_job(conn, job["id"], "done", solve_time_s=msg.solve_time_s):
                self.stats["ignored_results"] += 1
                return
            if isinstance(msg, KinResult):
                stats = dict(
                    kin_solve_time_s=msg.solve_time_s,
                    kin_iterations=msg.iterations,
                    kin_status=msg.status,
                    max_violation=msg.max_violation,
                    reason=msg.reason,
                )
                search.record_kin(conn, job, msg.feasible, msg.j_kin, msg.configurations, stats)
                self._adopt_new_jobs(conn, search)
            else:
                j_to = search.record_to(conn, job, msg.converged, msg.j_res, msg.j_jerk)
                store.insert_solution(
                    conn,
                    run_id=job["run_id"],
                    node_id=job["node_id"],
                    job_id=job["id"],
                    converged=msg.converged,
                    valid=msg.valid,
                    j_res=msg.j_res,
                    j_jerk=msg.j_jerk,
                    j_to=j_to,
                    durations=list(msg.durations),
                    solve_time_s=msg.solve_time_s,
                    iterations=msg.iterations,
                    status=msg.status,
                    residuals=msg.residuals,
                    trajectory=_trajectory_blob(msg.trajectory),
                )
        self.jobs.pop(job["id"], None)
        self.stats[f"{job['kind']}_done"] += 1

    def _adopt_new_jobs(self, conn: Any, search: Search) -> None:
        for job_id in search.new_jobs:
            row = conn.execute(store.jobs.select().where(store.jobs.c.id == job_id))
            self.jobs[job_id] = dict(row.mappings().one())
        search.new_jobs.clear()

    def _attempt_failed(self, conn: Any, job: dict, error: str) -> None:
        """Requeue, or fail for good after ``max_attempts`` (the run goes on)."""
        for worker in self.workers.values():
            if worker.job_id == job["id"]:
                worker.job_id = None
        if job["attempts"] < self.max_attempts:
            store.requeue_job(conn, job["id"], error)
            job.update(status="queued", worker=None, lease_until=None, error=error)
            self.stats["requeued"] += 1
            return
        reason = f"failed after {job['attempts']} attempts: {error}"
        if not store.finish_job(conn, job["id"], "failed", error=reason):
            return
        search = self.searches[job["run_id"]]
        if job["kind"] == "kin":
            search.record_kin_failed(conn, job, reason)
        else:
            search.record_to_failed(conn, job, reason)
        self.jobs.pop(job["id"], None)
        self.stats["failed"] += 1
        log.warning("job %s (%s) %s", job["id"], job["kind"], reason)

    # ------------------------------------------------------------ leases
    def expire_leases(self) -> None:
        now = self.clock()
        expired = [
            j
            for j in self.jobs.values()
            if j["status"] == "leased" and j["lease_until"] is not None and j["lease_until"] < now
        ]
        for job in expired:
            worker = self.workers.get(job["worker"])
            if worker is not None:
                worker.idle = False  # presumed stuck until it sends a credit again
            with self.engine.begin() as conn:
                self._attempt_failed(conn, job, f"lease expired on worker {job['worker']}")
            self.stats["leases_expired"] += 1

    # ------------------------------------------------------------ dispatch
    def dispatch(self) -> None:
        """Give every idle worker one job (TO first, then requeued kin, then a selection)."""
        for worker in sorted((w for w in self.workers.values() if w.idle), key=lambda w: w.id):
            job = self._next_job(worker)
            if job is None:
                continue
            self._lease(worker, job)

    def _next_job(self, worker: WorkerState) -> dict | None:
        queued = [j for j in self.jobs.values() if j["status"] == "queued"]
        for kind in CAN_DO[worker.kind]:
            mine = [j for j in queued if j["kind"] == kind]
            if mine:
                return min(mine, key=lambda j: j["id"])
            if kind == "kin":
                return self._new_expansion()
        return None

    def _new_expansion(self) -> dict | None:
        run_ids = sorted(self.searches)
        for k in range(len(run_ids)):
            search = self.searches[run_ids[(self._rr + k) % len(run_ids)]]
            with self.engine.begin() as conn:
                expansion = search.select(conn)
                if expansion is None:
                    continue
                job = (
                    conn.execute(store.jobs.select().where(store.jobs.c.id == expansion.job_id))
                    .mappings()
                    .one()
                )
            self._rr = (self._rr + k + 1) % len(run_ids)
            self.jobs[expansion.job_id] = dict(job)
            return self.jobs[expansion.job_id]
        return None

    def _lease(self, worker: WorkerState, job: dict) -> None:
        until = self.clock() + self.lease_s[job["kind"]]
        with self.engine.begin() as conn:
            if not store.lease_job(conn, job["id"], worker.id, until):
                return
        job.update(
            status="leased", worker=worker.id, lease_until=until, attempts=job["attempts"] + 1
        )
        worker.idle, worker.job_id = False, job["id"]
        search = self.searches[job["run_id"]]
        message = Job(
            job_id=job["id"],
            run_id=job["run_id"],
            kind=job["kind"],
            attempt=job["attempts"],
            scenario_name=search.scenario_name,
            scenario_text=search.scenario_text,
            prefix=job["prefix"],
            configurations=search.warm_start(job),
        )
        self.session.put(self.keys.jobs_for(worker.id), message.encode())
        self.stats["leased"] += 1

    # ------------------------------------------------------------ runs ending
    def _close_finished(self) -> None:
        for run_id, search in list(self.searches.items()):
            if not search.finished:
                continue
            status, reason = search.end_reason()
            with self.engine.begin() as conn:
                store.update_run(
                    conn, run_id, status=status, reason=reason, finished_at=time.time()
                )
            del self.searches[run_id]
            self.finished.append(run_id)
            log.info("run %s %s: %s", run_id, status, reason)


def _trajectory_blob(trajectory: dict | None) -> bytes | None:
    from common.messages import encode_arrays

    return encode_arrays(trajectory) if trajectory else None
