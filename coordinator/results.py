"""Results on the wire vs the open lease, and what an accepted result writes.

``mismatch`` is the gate: a ``KinResult``/``ToResult``/``JobFailed`` is applied only if
its job is leased right now, to the worker that sent it, for the attempt it names, and
it carries that lease's token (compared in constant time). Anything else — an unknown
job id, a late result of an earlier attempt, another worker's result, a forged or
missing token — is rejected with a reason the scheduler counts and logs.

``record`` writes an accepted result: the job row (``done`` exactly once), the tree
(``Search.record_kin``/``record_to``) and, for a TO job, the ``solutions`` row.
"""

from __future__ import annotations

import hmac
import secrets

from sqlalchemy import Connection

from common.messages import KinResult, Result, ToResult, encode_arrays
from coordinator import store
from coordinator.mcts import Search

TOKEN_BYTES = 16  # 128 bits from the OS's CSPRNG, 32 hex characters on the wire


def new_token() -> str:
    return secrets.token_hex(TOKEN_BYTES)


def mismatch(job: dict | None, msg: Result) -> str | None:
    """None if ``msg`` comes from the holder of ``job``'s open lease; else the reason."""
    if job is None:
        return "unknown_job"
    if job["status"] != "leased" or not job.get("token"):
        return "not_leased"
    if job["worker"] != msg.worker:
        return "wrong_worker"
    if job["attempts"] != msg.attempt:
        return "wrong_attempt"
    if not hmac.compare_digest(job["token"].encode(), msg.token.encode()):
        return "wrong_token"
    return None


def record(conn: Connection, search: Search, job: dict, msg: KinResult | ToResult) -> bool:
    """Apply an accepted result; False if the job had already left queued/leased."""
    if not store.finish_job(conn, job["id"], "done", solve_time_s=msg.solve_time_s):
        return False
    if isinstance(msg, KinResult):
        stats = dict(
            kin_solve_time_s=msg.solve_time_s,
            kin_iterations=msg.iterations,
            kin_status=msg.status,
            max_violation=msg.max_violation,
            reason=msg.reason,
        )
        search.record_kin(conn, job, msg.feasible, msg.j_kin, msg.configurations, stats)
        return True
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
        trajectory=encode_arrays(msg.trajectory) if msg.trajectory else None,
    )
    return True
