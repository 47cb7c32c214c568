"""Results vs the open lease, and the one way a result is applied.

``mismatch`` is the gate: a ``KinResult``/``ToResult``/``SimResult``/``JobFailed`` is
applied only if its job is leased right now, to the worker that sent it, for the
attempt it names, and it carries that lease's token (compared in constant time).
Anything else — an unknown job id, a late result of an earlier attempt, another
worker's result, a forged or missing token — is rejected with a reason the scheduler
counts and logs.

``apply`` writes an accepted result, whoever answered the job: the job row (``done``
exactly once), the shared result cache for a worker's result (``RunCache.remember``,
unless the owner has it off), then the job's owner (``JobOwner.kin_done``/``to_done``/
``sim_done``: tree, node and solution rows, or an audit's verdict). The scheduler calls
it for a result off the wire; ``replay`` calls it for a result the cache holds, which is
never sent to a worker (``jobs.cached``, no solver time). A rollout (``SimResult``) never
goes to the cache and never reaches the tree: its wall time is the job's
``solve_time_s``.
"""

from __future__ import annotations

import hmac
import secrets

from sqlalchemy import Connection

from locoman.common.messages import KinResult, Result, SimResult, ToResult
from locoman.common.results import KinematicResult, SimulationResult, TrajectoryResult
from locoman.common.statuses import JobKind, JobStatus
from locoman.coordinator.owners.owner import JobOwner
from locoman.coordinator.search.results import unusable
from locoman.coordinator.store.job_rows import JobRow, finish_job

TOKEN_BYTES = 16  # 128 bits from the OS's CSPRNG, 32 hex characters on the wire

EXPECTED = {JobKind.KIN: KinResult, JobKind.TO: ToResult, JobKind.SIM: SimResult}
"""The result message of each job kind."""

AnyResult = KinematicResult | TrajectoryResult | SimulationResult


def new_token() -> str:
    return secrets.token_hex(TOKEN_BYTES)


def mismatch(job: JobRow | None, msg: Result) -> str | None:
    """None if ``msg`` comes from the holder of ``job``'s open lease; else the reason."""
    if job is None:
        return "unknown_job"
    if job.status != JobStatus.LEASED or not job.token:
        return "not_leased"
    if job.worker != msg.worker:
        return "wrong_worker"
    if job.attempts != msg.attempt:
        return "wrong_attempt"
    if not hmac.compare_digest(job.token.encode(), msg.token.encode()):
        return "wrong_token"
    return None


def unusable_message(job: JobRow, msg: KinResult | ToResult | SimResult) -> str | None:
    """Why an accepted result message cannot be applied (the attempt fails), or None."""
    expected = EXPECTED[JobKind(job.kind)]
    if not isinstance(msg, expected):
        return f"worker sent {msg.TYPE} for a {job.kind} job"
    if not isinstance(msg, ToResult):  # only a TO result carries a value the tree backs up
        return None
    problem = unusable(job.kind, msg.result)
    return None if problem is None else f"worker sent {problem}"


def apply(
    conn: Connection, owner: JobOwner, job: JobRow, result: AnyResult, cached: bool = False
) -> list[JobRow] | None:
    """Apply an accepted result of ``job`` (a worker's, or ``cached`` from the result
    cache); the new job rows it queued, or None if the job had already left
    queued/leased."""
    if isinstance(result, SimulationResult):
        if not finish_job(conn, job.id, JobStatus.DONE, solve_time_s=result.wall_time_s):
            return None
        return owner.sim_done(conn, job, result)
    solve_time_s = 0.0 if cached else result.solve_time_s
    if not finish_job(conn, job.id, JobStatus.DONE, solve_time_s=solve_time_s, cached=cached):
        return None
    if not cached:
        owner.cache.remember(conn, job, result)
    if isinstance(result, KinematicResult):
        return owner.kin_done(conn, job, result)
    return owner.to_done(conn, job, result)


def replay(conn: Connection, owner: JobOwner, job: JobRow) -> list[JobRow] | None:
    """A queued ``job`` the shared result cache answers: done from it, applied as a
    worker's result would be; the job rows it queued, or None on a miss."""
    hit = owner.cache.lookup(conn, job)
    if hit is None:
        return None
    new_jobs = apply(conn, owner, job, hit.result, cached=True)
    if new_jobs is not None:
        owner.cache.count_hit(conn, hit)
    return new_jobs
