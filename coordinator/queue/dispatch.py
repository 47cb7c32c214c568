"""Dispatch: one job for every idle worker (step 2 of ``coordinator.queue.scheduler``).

For each idle worker, in id order, the next job its kind can do (``CAN_DO``: a ``to``
worker takes TO and sim jobs, an ``any`` worker everything, a ``kin`` worker kin jobs):
a queued TO job first (a run's or a pruning audit's), then a sim job (a validated
solution's MuJoCo rollout), then a requeued kin job, then a new expansion chosen by a
run's tree (``RunRecorder.select``, runs taken round robin). A job the shared result
cache answers (``coordinator.store.cache``; never a sim job) is recorded at once and never
published; the worker takes the next one (at most ``MAX_HITS_PER_POLL`` hits per poll).
Otherwise the job is leased in the database (``queued -> leased``, ``attempts + 1``,
``lease_until`` from ``lease_s`` of its kind), committed, and published as a ``Job`` with
a fresh 128-bit lease token on the worker's own key; the scenario text goes along only
while the worker is not known to hold it, a TO retry's guess (``coordinator.search.retry``) goes
along as a trajectory and so does a sim job's plan (``RunRecorder.plan``). A sim job
whose solution holds no readable trajectory fails at once: no worker could roll it out.

``Dispatch`` is the ``Scheduler``'s half that does this; it uses the scheduler's
``registry``, ``jobs``, ``searches``, ``begin``, ``session``, ``keys``, ``stats``,
``clock``, ``lease_s``, ``_source`` and ``_failed_for_good``.
"""

from __future__ import annotations

from typing import Any

from common.messages import Job
from common.statuses import JobKind, JobStatus
from coordinator import store
from coordinator.queue import gate
from coordinator.queue.registry import WorkerState
from coordinator.store import cache

MAX_HITS_PER_POLL = 256
CAN_DO = {"kin": ("kin",), "to": ("to", "sim"), "any": ("to", "sim", "kin")}


class Dispatch:
    """Idle workers get jobs: cache replays, leases, ``Job`` messages."""

    registry: Any
    jobs: dict[int, dict]
    searches: dict[int, Any]

    def dispatch(self) -> None:
        """Give every idle worker one job (TO first, then sim, then requeued kin, then a
        selection); jobs answered by the cache are recorded on the way and the worker
        takes the next."""
        hits = 0
        for worker in sorted((w for w in self.registry.values() if w.idle), key=lambda w: w.id):
            while True:
                job = self._next_job(worker)
                if job is None:
                    break
                if self._replay(job):
                    hits += 1
                    if hits >= MAX_HITS_PER_POLL:
                        return
                    continue
                if self._lease(worker, job):
                    break

    def _replay(self, job: dict) -> bool:
        """A queued job answered from the shared result cache; False on a miss."""
        search = self._source(job)
        with self.begin() as conn:
            new_jobs = cache.replay(conn, search, job)
        if new_jobs is None:
            return False
        for row in new_jobs:
            self.jobs[row["id"]] = row
        self.jobs.pop(job["id"], None)
        self.stats["cache_hits"] += 1
        return True

    def _next_job(self, worker: WorkerState) -> dict | None:
        queued = [j for j in self.jobs.values() if j["status"] == JobStatus.QUEUED]
        for kind in CAN_DO[worker.kind]:
            mine = [j for j in queued if j["kind"] == kind]
            if mine:
                return min(mine, key=lambda j: j["id"])
            if kind == JobKind.KIN:
                return self._new_expansion()
        return None

    def _new_expansion(self) -> dict | None:
        run_ids = sorted(self.searches)
        for k in range(len(run_ids)):
            search = self.searches[run_ids[(self._rr + k) % len(run_ids)]]
            with self.begin() as conn:
                job = search.select(conn)
            if job is None:
                continue
            self._rr = (self._rr + k + 1) % len(run_ids)
            self.jobs[job["id"]] = job
            return job
        return None

    def _lease(self, worker: WorkerState, job: dict) -> bool:
        """Lease ``job`` to ``worker`` and publish it; False if the worker is still idle
        (a sim job without a plan failed instead, and the worker takes the next job)."""
        until = self.clock() + self.lease_s[job["kind"]]
        token = gate.new_token()
        search = self._source(job)
        plan = None
        with self.begin() as conn:
            if job["kind"] == JobKind.SIM:
                plan = search.plan(conn, job)
                if plan is None:
                    self._no_plan(conn, job)
                    return False
            if not store.lease_job(conn, job["id"], worker.id, until):
                return True
            self.registry.leased(conn, worker, job["id"])
            guess = search.guess(conn, job) if job["kind"] == JobKind.TO else None
        send_text = search.scenario_digest not in worker.scenarios
        job.update(
            status=JobStatus.LEASED,
            worker=worker.id,
            lease_until=until,
            attempts=job["attempts"] + 1,
            token=token,
            sent_text=send_text,
        )
        message = Job(
            job_id=job["id"],
            run_id=job["run_id"],
            kind=job["kind"],
            attempt=job["attempts"],
            scenario_digest=search.scenario_digest,
            scenario_name=search.scenario_name,
            scenario_text=search.scenario_text if send_text else None,
            prefix=job["prefix"],
            configurations=search.warm_start(job) if job["kind"] != JobKind.SIM else None,
            guess=guess,
            plan=plan,
            token=token,
        )
        self.session.put(self.keys.jobs_for(worker.id), message.encode())
        self.stats["leased"] += 1
        self.stats["scenario_texts_sent"] += send_text
        return True

    def _no_plan(self, conn, job: dict) -> None:
        """A sim job whose solution has no readable trajectory: failed for good at once."""
        reason = f"solution {job['solution_id']} has no readable trajectory to roll out"
        if store.finish_job(conn, job["id"], JobStatus.FAILED, error=reason):
            self._failed_for_good(conn, job, reason)
