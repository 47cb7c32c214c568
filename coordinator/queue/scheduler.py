"""The job queue over Zenoh: pull credits, per-worker keys, leases, retries, liveliness.

Zenoh has no competing consumers, so the coordinator chooses the worker:

1. A worker declares its liveliness token ``locoman/<c>/workers/<kind>/<id>`` (it
   joins, ``coordinator.queue.registry``) and sends ``Ready`` (one pull credit) on
   ``locoman/<c>/ready`` when idle (again every second while idle). A credit counts
   only from a worker whose token is live.
2. Every idle worker gets one job (``coordinator.queue.dispatch``): TO jobs first (a run's,
   or a pruning audit's: ``add_audit``, ``coordinator.owners.audit``), then sim jobs (MuJoCo
   rollouts of validated solutions, runs with ``--simulate``), then requeued kin jobs,
   then a new selection by a run's tree; a job the shared cache answers is recorded
   at once instead; otherwise it is leased in the DB and published with a fresh lease
   token on the worker's own key ``locoman/<c>/jobs/<id>``.
3. A result on ``locoman/<c>/results`` is applied only if job id, attempt, worker and
   token match the open lease (``coordinator.queue.gate``); anything else is counted and
   logged, never applied. An accepted result goes to ``gate.apply``, the same function
   that applies a cached one: it writes the job row and hands the result to the job's
   owner (``coordinator.owners``). ``finish_job`` moves a job out of queued/leased exactly once.
4. A lease that expires or a liveliness DELETE puts the job back to ``queued``; a
   ``JobFailed`` from the leaseholder does the same; after ``max_attempts`` attempts the
   job is ``failed`` with its reason and the run goes on (a failed sim job leaves its
   solution not simulated and the tree untouched).

Zenoh callbacks only push raw bytes onto a queue; all work happens in ``poll``. Every
write goes through ``begin`` (the coordinator's lease fence). No message can stop the
loop: a bad one is counted (``stats``) and logged at most once per 10 s per kind.
"""

from __future__ import annotations

import logging
import queue
import time
from collections import Counter
from collections.abc import Callable
from contextlib import AbstractContextManager
from typing import Any

from sqlalchemy import Connection, Engine

from locoman.common.errors import DecodeError, LeaseError, StoreError
from locoman.common.messages import (
    MISSING_SCENARIO,
    JobFailed,
    KinResult,
    Ready,
    Result,
    SimResult,
    ToResult,
    decode,
)
from locoman.common.ratelog import RateLimitedLog
from locoman.common.statuses import JobKind, JobStatus
from locoman.common.transport import Keys
from locoman.coordinator import store
from locoman.coordinator.owners.audit import AuditRecorder
from locoman.coordinator.owners.owner import JobOwner
from locoman.coordinator.owners.run import RunRecorder
from locoman.coordinator.queue import gate
from locoman.coordinator.queue.dispatch import Dispatch
from locoman.coordinator.queue.registry import Registry, WorkerState
from locoman.coordinator.store.job_rows import JobRow

log = logging.getLogger("locoman.scheduler")

DEFAULT_LEASE_S = {"kin": 120.0, "to": 1800.0, "sim": 300.0}
"""Job lease per kind [s]: a rollout of a ~2 s plan takes seconds, plus a one-time model build."""
DEFAULT_MAX_ATTEMPTS = 3
#: readies from one id without a liveliness token before the warning (workers send one a
#: second, so a live worker's token has arrived long before the third)
UNLIVE_READIES_WARN = 3
#: ids whose unmatched readies are counted at most (forged ids cannot grow it unbounded)
UNLIVE_IDS_KEPT = 1024
_EXPECTED = {"ready": (Ready,), "results": (KinResult, ToResult, SimResult, JobFailed)}


class Scheduler:
    """Leases jobs of the registered runs and audits to idle workers and applies their
    results. ``runs`` and ``audits`` are the job owners (``JobOwner``) by id; ``jobs``
    the active (queued/leased) ``JobRow``s by id."""

    def __init__(
        self,
        engine: Engine,
        session: Any,
        keys: Keys,
        *,
        lease_s: dict[str, float] | None = None,
        max_attempts: int = DEFAULT_MAX_ATTEMPTS,
        clock: Callable[[], float] = time.time,
        begin: Callable[[], AbstractContextManager[Connection]] | None = None,
    ) -> None:
        self.engine, self.session, self.keys = engine, session, keys
        self.begin = begin or engine.begin
        self.lease_s = {**DEFAULT_LEASE_S, **(lease_s or {})}
        self.max_attempts = max_attempts
        self.clock = clock
        self.events: queue.SimpleQueue = queue.SimpleQueue()
        self.registry = Registry()
        self.runs: dict[int, RunRecorder] = {}
        self.audits: dict[int, AuditRecorder] = {}
        self.jobs: dict[int, JobRow] = {}
        self.stats: Counter = Counter()
        self.finished: list[int] = []
        self.finished_audits: list[int] = []
        self.warn = RateLimitedLog(log)
        # credits per id that holds no liveliness token (bounded: ids can be forged)
        self._unlive: Counter = Counter()
        self._subs: list[Any] = []
        self.dispatcher = Dispatch(
            jobs=self.jobs,
            runs=self.runs,
            owner_of=self.owner_of,
            registry=self.registry,
            begin=self.begin,
            session=session,
            keys=keys,
            lease_s=self.lease_s,
            clock=clock,
            stats=self.stats,
            fail_for_good=self._failed_for_good,
        )

    @property
    def workers(self) -> dict[str, WorkerState]:
        return self.registry.workers

    # ------------------------------------------------------------ zenoh side
    def start(self) -> None:
        """Declare the subscribers; callbacks only enqueue."""
        put = self.events.put
        with self.begin() as conn:
            self.registry.reset(conn)
        self._subs = [
            self.session.declare_subscriber(
                self.keys.ready, lambda s: put(("ready", s.payload.to_bytes()))
            ),
            self.session.declare_subscriber(
                self.keys.results, lambda s: put(("results", s.payload.to_bytes()))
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
    def add_run(self, run_id: int) -> RunRecorder:
        """Start (or resume) a run: its tree and its active jobs come from the store."""
        with self.begin() as conn:
            owner = RunRecorder.load(conn, run_id)
            active = store.active_jobs(conn, run_id)
        for job in active:
            self.jobs[job.id] = job
        self.runs[run_id] = owner
        return owner

    def add_audit(self, audit: AuditRecorder) -> None:
        """A pruning audit's TO jobs (the audit loaded by the caller): dispatched like a
        run's, their results written as its verdicts."""
        with self.begin() as conn:
            active = store.active_jobs(conn, audit_id=audit.audit_id)
        for job in active:
            self.jobs[job.id] = job
        self.audits[audit.audit_id] = audit

    def owner_of(self, job: JobRow) -> JobOwner:
        """Whose job it is: the run's search, or the audit's (``jobs.audit_id``)."""
        return self.runs[job.run_id] if job.audit_id is None else self.audits[job.audit_id]

    def dispatch(self) -> None:
        """Every idle worker gets a job (``coordinator.queue.dispatch``)."""
        self.dispatcher.dispatch()

    # ------------------------------------------------------------ main step
    def poll(self, timeout: float = 0.05) -> int:
        """Handle every pending event (waiting up to ``timeout`` for the first), then
        expire leases, dispatch to idle workers and close finished runs. A result is
        followed by a dispatch at once: the worker that sent it, and the jobs it queued,
        do not wait for the rest of a burst of results to be recorded (with 64 workers
        a burst held the next jobs for up to ~0.5 s)."""
        handled = 0
        try:
            item = self.events.get(timeout=timeout) if timeout > 0 else self.events.get_nowait()
            while True:
                self._guarded(item)
                handled += 1
                if item[0] == "results":
                    self.dispatch()
                item = self.events.get_nowait()
        except queue.Empty:
            pass
        self.expire_leases()
        self.dispatch()
        self._close_finished()
        return handled

    def _guarded(self, item: tuple) -> None:
        """One event; a bug triggered by a message is counted and logged, not fatal."""
        try:
            self._handle(item)
        except (LeaseError, StoreError):
            raise
        except Exception as exc:
            if type(exc).__module__.startswith("sqlalchemy"):
                raise
            self.stats["internal_errors"] += 1
            log.exception("error while handling a %s event: %s", item[0], exc)

    def _handle(self, item: tuple) -> None:
        if item[0] == "live":
            self._on_liveliness(item[1].endswith("DELETE"), item[2])
            return
        key = item[0]
        try:
            msg = decode(item[1])
            if not isinstance(msg, _EXPECTED[key]):
                raise DecodeError(f"a {msg.TYPE} message does not belong on the {key} key")
        except DecodeError as exc:
            self.stats["bad_messages"] += 1
            self.stats[f"bad_messages_{key}"] += 1
            self.warn.warn("bad messages", "dropped a bad message on %s: %s", key, exc)
            return
        if isinstance(msg, Ready):
            self._on_ready(msg)
        else:
            self._on_result(msg)

    # ------------------------------------------------------------ workers
    def _on_liveliness(self, deleted: bool, key: str) -> None:
        parsed = self.keys.parse_worker_token(key)
        if parsed is None:
            self.stats["bad_liveliness"] += 1
            self.warn.warn("bad liveliness", "ignored a liveliness token on %s", key[:200])
            return
        kind, worker_id = parsed
        with self.begin() as conn:
            if not deleted:
                if self.registry.join(conn, kind, worker_id) is not None:
                    self.stats["workers_joined"] += 1
                return
            worker = self.registry.leave(conn, worker_id)
            if worker is None:
                return
            self.stats["workers_lost"] += 1
            job = self.jobs.get(worker.job_id) if worker.job_id is not None else None
            if job is not None and job.status == JobStatus.LEASED and job.worker == worker_id:
                self._attempt_failed(conn, job, f"worker {worker_id} disappeared (liveliness lost)")

    def _on_ready(self, msg: Ready) -> None:
        worker = self.registry.ready(self.begin, msg)
        if worker is None:
            self.stats["ready_not_live"] += 1
            # a starting worker's first credit can overtake its liveliness token (two
            # keys, no order between them): warn only once an id keeps sending without one
            if len(self._unlive) >= UNLIVE_IDS_KEPT:
                self._unlive.clear()
            self._unlive[msg.worker] += 1
            if self._unlive[msg.worker] >= UNLIVE_READIES_WARN:
                self.warn.warn(
                    "ready without liveliness",
                    "ignored %d readies from %s: it holds no live liveliness token",
                    self._unlive[msg.worker],
                    msg.worker,
                )
            return
        self._unlive.pop(msg.worker, None)
        if worker.job_id is None:  # a credit from a busy worker is stale: the lease decides
            worker.idle = True

    # ------------------------------------------------------------ results
    def _on_result(self, msg: KinResult | ToResult | SimResult | JobFailed) -> None:
        job = self.jobs.get(msg.job_id)
        reason = gate.mismatch(job, msg)
        if reason is not None:
            self.stats["rejected_results"] += 1
            self.stats[f"rejected_{reason}"] += 1
            self.warn.warn(
                f"rejected results ({reason})",
                "rejected a %s for job %s from %s: %s",
                msg.TYPE,
                msg.job_id,
                msg.worker,
                reason.replace("_", " "),
            )
            return
        owner = self.owner_of(job)
        self._note_scenario(job, msg, owner.scenario_digest)
        with self.begin() as conn:
            if isinstance(msg, JobFailed):
                self.registry.finished(conn, msg.worker, failed=True)
                self._attempt_failed(conn, job, msg.error)
                return
            problem = gate.unusable_message(job, msg)
            if problem is not None:
                self.registry.finished(conn, msg.worker, failed=True)
                self._attempt_failed(conn, job, problem)
                return
            new_jobs = gate.apply(conn, owner, job, msg.result)
            if new_jobs is None:
                self.stats["rejected_results"] += 1
                self.stats["rejected_not_leased"] += 1
                return
            self.registry.finished(conn, msg.worker, failed=False)
        for row in new_jobs:
            self.jobs[row.id] = row
        self.jobs.pop(job.id, None)
        self.stats[f"{job.kind}_done"] += 1

    def _note_scenario(self, job: JobRow, msg: Result, digest: str) -> None:
        """What the worker now holds: the digest it was sent, unless it says it lacks it."""
        worker = self.registry.get(msg.worker)
        if worker is None:
            return
        if isinstance(msg, JobFailed) and msg.error.startswith(MISSING_SCENARIO):
            worker.scenarios.discard(digest)
            self.stats["scenario_resent"] += 1
        elif job.sent_text:
            worker.scenarios.add(digest)

    def _attempt_failed(self, conn: Connection, job: JobRow, error: str) -> None:
        """Requeue, or fail for good after ``max_attempts`` (the run goes on)."""
        self.registry.released(conn, job.id)
        if job.attempts < self.max_attempts:
            store.requeue_job(conn, job.id, error)
            self.jobs[job.id] = job.replace(
                status=JobStatus.QUEUED, worker=None, lease_until=None, error=error, token=None
            )
            self.stats["requeued"] += 1
            return
        reason = f"failed after {job.attempts} attempts: {error}"
        if not store.finish_job(conn, job.id, JobStatus.FAILED, error=reason):
            return
        self._failed_for_good(conn, job, reason)

    def _failed_for_good(self, conn: Connection, job: JobRow, reason: str) -> None:
        """A job already ``failed`` in its row: its owner records it (a kin job's failed
        child, a TO job's penalty, a sim job counted out), the job leaves the queue."""
        owner = self.owner_of(job)
        if job.kind == JobKind.KIN:
            owner.kin_failed(conn, job, reason)
        elif job.kind == JobKind.SIM:
            owner.sim_failed(conn, job, reason)
        else:
            owner.to_failed(conn, job, reason)
        self.jobs.pop(job.id, None)
        self.stats["failed"] += 1
        log.warning("job %s (%s) %s", job.id, job.kind, reason)

    # ------------------------------------------------------------ leases
    def expire_leases(self) -> None:
        now = self.clock()
        expired = [
            j
            for j in self.jobs.values()
            if j.status == JobStatus.LEASED and j.lease_until is not None and j.lease_until < now
        ]
        for job in expired:
            worker = self.registry.get(job.worker)
            if worker is not None:
                worker.idle = False  # presumed stuck until it sends a credit again
            with self.begin() as conn:
                self._attempt_failed(conn, job, f"lease expired on worker {job.worker}")
            self.stats["leases_expired"] += 1

    # ------------------------------------------------------------ runs ending
    def _close_finished(self) -> None:
        for run_id, owner in list(self.runs.items()):
            if not owner.finished:
                continue
            with self.begin() as conn:
                line = owner.close(conn)
            del self.runs[run_id]
            self.finished.append(run_id)
            log.info("%s", line)
        for audit_id, audit in list(self.audits.items()):
            if audit.finished:
                with self.begin() as conn:
                    audit.close(conn)
                del self.audits[audit_id]
                self.finished_audits.append(audit_id)
