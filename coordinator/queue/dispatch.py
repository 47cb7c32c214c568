"""Dispatch: one job for every idle worker (step 2 of ``coordinator.queue.scheduler``).

For each idle worker, in id order, the next job its kind can do (``CAN_DO``: a ``to``
worker takes TO and sim jobs, an ``any`` worker everything, a ``kin`` worker kin jobs):
a queued TO job first (a run's or a pruning audit's), then a sim job (a validated
solution's MuJoCo rollout), then a requeued kin job, then a new expansion chosen by a
run's tree (``RunRecorder.choose``, runs taken round robin; a run whose tree found
nothing to expand is not asked again until it has recorded a result: the same tree
gives the same answer, and every idle worker's credit would otherwise pay a selection
and a transaction for it). A job the shared result
cache answers (``gate.replay``; never a sim job) is applied at once and never
published; the worker takes the next one (at most ``MAX_HITS_PER_POLL`` hits per poll).
Otherwise the job is leased in the database (``queued -> leased``, ``attempts + 1``,
``lease_until`` from ``lease_s`` of its kind), committed, and published as a ``Job`` with
a fresh 128-bit lease token on the worker's own key; the scenario text goes along only
while the worker is not known to hold it, a TO retry's guess (``coordinator.search.retry``)
goes along as a trajectory and so does a sim job's plan (``RunRecorder.plan``). A sim job
whose solution holds no readable trajectory fails at once: no worker could roll it out.
What one worker's dispatch writes (the chosen expansion's kin job, the cache's answers,
the lease) is one transaction: ``begin`` inside it joins the first one.

``Dispatch`` is a collaborator of the ``Scheduler``: it is handed the active jobs, the
owners, the registry and the session it needs, and calls back ``fail_for_good`` for a
job that fails here.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager, ExitStack, contextmanager
from typing import Protocol

from sqlalchemy import Connection

from locoman.common.messages import Job
from locoman.common.statuses import JobKind, JobStatus
from locoman.common.transport import Keys
from locoman.coordinator.owners.owner import JobOwner
from locoman.coordinator.owners.run import RunRecorder
from locoman.coordinator.queue import gate
from locoman.coordinator.queue.registry import Registry, WorkerState
from locoman.coordinator.store.job_rows import JobRow, finish_job, lease_job

MAX_HITS_PER_POLL = 256
CAN_DO = {"kin": ("kin",), "to": ("to", "sim"), "any": ("to", "sim", "kin")}


class Publisher(Protocol):
    """The part of a Zenoh session dispatch uses."""

    def put(self, key: str, payload: bytes) -> None: ...


class Dispatch:
    """Idle workers get jobs: cache replays, leases, ``Job`` messages."""

    def __init__(
        self,
        *,
        jobs: dict[int, JobRow],
        runs: dict[int, RunRecorder],
        owner_of: Callable[[JobRow], JobOwner],
        registry: Registry,
        begin: Callable[[], AbstractContextManager[Connection]],
        session: Publisher,
        keys: Keys,
        lease_s: dict[str, float],
        clock: Callable[[], float],
        stats: Counter,
        fail_for_good: Callable[[Connection, JobRow, str], None],
    ) -> None:
        self.jobs, self.runs, self.owner_of = jobs, runs, owner_of
        self.registry, self.session, self.keys = registry, session, keys
        self.lease_s, self.clock, self.stats = lease_s, clock, stats
        self.fail_for_good = fail_for_good
        self._rr = 0
        # run id -> its tree's ``changes`` when its last selection found nothing
        self._nothing_at: dict[int, int] = {}
        self._outer_begin = begin
        self.begin = self._begin
        self._scope: ExitStack | None = None  # a worker's dispatch: its one transaction
        self._conn: Connection | None = None
        self._outbox: list[tuple[str, bytes]] = []  # Job messages published after commit
        self._hits = 0

    def dispatch(self) -> None:
        """Give every idle worker one job (TO first, then sim, then requeued kin, then a
        new expansion); jobs answered by the cache are applied on the way and the worker
        takes the next. What one worker's dispatch writes is one transaction (``begin``
        joins it), and its ``Job`` is published once that transaction has committed."""
        self._hits = 0
        for worker in sorted((w for w in self.registry.values() if w.idle), key=lambda w: w.id):
            try:
                with ExitStack() as self._scope:
                    full = self._serve(worker)
            finally:
                self._scope = self._conn = None
            for key, payload in self._outbox:
                self.session.put(key, payload)
            self._outbox.clear()
            if full:
                return

    def _serve(self, worker: WorkerState) -> bool:
        """One job for ``worker`` (cache hits applied on the way); True once this poll's
        ``MAX_HITS_PER_POLL`` hits are reached."""
        while True:
            job = self._next_job(worker)
            if job is None:
                return False
            leased = self._lease(worker, job)
            if leased is None:  # the cache answered it: the worker takes the next job
                self._hits += 1
                if self._hits >= MAX_HITS_PER_POLL:
                    return True
                continue
            if leased:
                return False

    @contextmanager
    def _begin(self) -> Iterator[Connection]:
        """A transaction; inside a worker's dispatch the one it opened first."""
        if self._scope is None:
            with self._outer_begin() as conn:
                yield conn
            return
        if self._conn is None:
            self._conn = self._scope.enter_context(self._outer_begin())
        yield self._conn

    def replay(self, job: JobRow) -> bool:
        """A queued job answered from the shared result cache; False on a miss."""
        with self.begin() as conn:
            return self._replay(conn, job)

    def _replay(self, conn: Connection, job: JobRow) -> bool:
        new_jobs = gate.replay(conn, self.owner_of(job), job)
        if new_jobs is None:
            return False
        for row in new_jobs:
            self.jobs[row.id] = row
        self.jobs.pop(job.id, None)
        self.stats["cache_hits"] += 1
        return True

    def _next_job(self, worker: WorkerState) -> JobRow | None:
        queued = [j for j in self.jobs.values() if j.status == JobStatus.QUEUED]
        for kind in CAN_DO[worker.kind]:
            mine = [j for j in queued if j.kind == kind]
            if mine:
                return min(mine, key=lambda j: j.id)
            if kind == JobKind.KIN:
                return self._new_expansion()
        return None

    def _new_expansion(self) -> JobRow | None:
        run_ids = sorted(self.runs)
        for k in range(len(run_ids)):
            run_id = run_ids[(self._rr + k) % len(run_ids)]
            owner = self.runs[run_id]
            if self._nothing_at.get(run_id) == owner.changes:
                self.stats["selections_skipped"] += 1
                continue
            with self.begin() as conn:
                job = owner.choose(conn)
            if job is None:
                self._nothing_at[run_id] = owner.changes
                continue
            self._nothing_at.pop(run_id, None)
            self._rr = (self._rr + k + 1) % len(run_ids)
            self.jobs[job.id] = job
            return job
        return None

    def _lease(self, worker: WorkerState, job: JobRow) -> bool | None:
        """Answer ``job`` from the cache, or else lease it to ``worker`` and queue its
        ``Job`` for publication; None for a cache hit, False if the worker is still idle
        (a sim job without a plan failed instead, and the worker takes the next job)."""
        until = self.clock() + self.lease_s[job.kind]
        token = gate.new_token()
        owner = self.owner_of(job)
        plan = None
        with self.begin() as conn:
            if self._replay(conn, job):
                return None
            if job.kind == JobKind.SIM:
                plan = owner.plan(conn, job)
                if plan is None:
                    self._no_plan(conn, job)
                    return False
            if not lease_job(conn, job.id, worker.id, until):
                return True
            self.registry.leased(conn, worker, job.id)
            guess = owner.guess(conn, job) if job.kind == JobKind.TO else None
        send_text = owner.scenario_digest not in worker.scenarios
        job = self.jobs[job.id] = job.replace(
            status=JobStatus.LEASED,
            worker=worker.id,
            lease_until=until,
            attempts=job.attempts + 1,
            token=token,
            sent_text=send_text,
        )
        message = Job(
            job_id=job.id,
            run_id=job.run_id,
            kind=job.kind,
            attempt=job.attempts,
            scenario_digest=owner.scenario_digest,
            scenario_name=owner.scenario_name,
            scenario_text=owner.scenario_text if send_text else None,
            prefix=job.prefix,
            configurations=owner.warm_start(job) if job.kind != JobKind.SIM else None,
            guess=guess,
            plan=plan,
            token=token,
        )
        self._outbox.append((self.keys.jobs_for(worker.id), message.encode()))
        self.stats["leased"] += 1
        self.stats["scenario_texts_sent"] += send_text
        return True

    def _no_plan(self, conn: Connection, job: JobRow) -> None:
        """A sim job whose solution has no readable trajectory: failed for good at once."""
        reason = f"solution {job.solution_id} has no readable trajectory to roll out"
        if finish_job(conn, job.id, JobStatus.FAILED, error=reason):
            self.fail_for_good(conn, job, reason)
