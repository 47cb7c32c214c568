"""Results on the wire vs the open lease, and what an accepted result writes.

``mismatch`` is the gate: a ``KinResult``/``ToResult``/``SimResult``/``JobFailed`` is
applied only if
its job is leased right now, to the worker that sent it, for the attempt it names, and
it carries that lease's token (compared in constant time). Anything else — an unknown
job id, a late result of an earlier attempt, another worker's result, a forged or
missing token — is rejected with a reason the scheduler counts and logs.

``record`` applies an accepted result: the job row (``done`` exactly once), the shared
result cache (``coordinator.store.cache``, unless the run has it off), then the run's recorder
(``coordinator.owners.run``: tree, node and solution rows). A rollout (``SimResult``) never
goes to the cache and never reaches the tree: the recorder writes its ``simulations``
row, and its wall time is the job's ``solve_time_s``.
"""

from __future__ import annotations

import hmac
import math
import secrets
from typing import TYPE_CHECKING

from sqlalchemy import Connection

from common.messages import KinResult, Result, SimResult, ToResult
from common.statuses import JobKind, JobStatus
from coordinator import store

if TYPE_CHECKING:  # the recorder imports the cache, which asks ``unusable``
    from coordinator.owners.run import RunRecorder

TOKEN_BYTES = 16  # 128 bits from the OS's CSPRNG, 32 hex characters on the wire


def new_token() -> str:
    return secrets.token_hex(TOKEN_BYTES)


def mismatch(job: dict | None, msg: Result) -> str | None:
    """None if ``msg`` comes from the holder of ``job``'s open lease; else the reason."""
    if job is None:
        return "unknown_job"
    if job["status"] != JobStatus.LEASED or not job.get("token"):
        return "not_leased"
    if job["worker"] != msg.worker:
        return "wrong_worker"
    if job["attempts"] != msg.attempt:
        return "wrong_attempt"
    if not hmac.compare_digest(job["token"].encode(), msg.token.encode()):
        return "wrong_token"
    return None


def unusable(kind: str, result) -> str | None:
    """Why a result of a ``kind`` job cannot be applied, or None: the tree backs a TO
    result's J_TO (eq. 15) up its path, so it must be finite. Asked of a worker's result
    (``unusable_message``) and of a cached one (``coordinator.store.cache``)."""
    if kind == JobKind.TO and not (result.j_to is not None and math.isfinite(result.j_to)):
        return "a trajectory result without a finite J_TO"
    return None


EXPECTED = {JobKind.KIN: KinResult, JobKind.TO: ToResult, JobKind.SIM: SimResult}
"""The result message of each job kind."""


def unusable_message(job: dict, msg: KinResult | ToResult | SimResult) -> str | None:
    """Why an accepted result message cannot be applied (the attempt fails), or None."""
    expected = EXPECTED[JobKind(job["kind"])]
    if not isinstance(msg, expected):
        return f"worker sent {msg.TYPE} for a {job['kind']} job"
    problem = unusable(job["kind"], msg.result)
    return None if problem is None else f"worker sent {problem}"


def record(conn: Connection, run: RunRecorder, job: dict, msg: KinResult | ToResult | SimResult):
    """Apply an accepted result; the new job rows it queued, or None if the job had
    already left queued/leased."""
    result = msg.result
    if isinstance(msg, SimResult):
        if not store.finish_job(conn, job["id"], JobStatus.DONE, solve_time_s=result.wall_time_s):
            return None
        return run.sim_done(conn, job, result)
    if not store.finish_job(conn, job["id"], JobStatus.DONE, solve_time_s=result.solve_time_s):
        return None
    run.cache.remember(conn, job, result)
    if isinstance(msg, KinResult):
        return run.kin_done(conn, job, result)
    return run.to_done(conn, job, result) or []
