"""The read side's queries: run progress, solution lists, the tree per depth, solve
times, the coordinator holding the database and its workers (read-only SQL: ``query``).

``coordinator.reports`` is what the CLI and the viewer call; these are its queries.
"""

from __future__ import annotations

import json
import time

from sqlalchemy import Connection, case, func, inspect, select

from locoman.common.results import FAKE_SOLVERS, failure_reason
from locoman.common.search_rules import recorded_rules
from locoman.common.statuses import JobKind, JobStatus, NodeStatus, WorkerStatus
from locoman.coordinator.store import lease as leases
from locoman.coordinator.store.run_rows import get_run
from locoman.coordinator.store.schema import (
    jobs,
    nodes,
    simulations,
    solutions,
    workers,
)


def progress(conn: Connection, run_id: int) -> dict:
    """One run at a glance: what ``locoman status`` prints. ``cache_hits`` (per kind:
    ``cache_hits_kin``, ``cache_hits_to``) counts its jobs done from the result cache;
    ``kin_time_s``/``to_time_s`` are the solver time this run paid (0 for a hit);
    ``retries`` the TO retries from a sibling's solution that returned
    (``coordinator.search.retry``) and ``retries_validated`` those that validated (both
    are among ``solutions``). With
    ``simulate`` (``--simulate``): ``simulated`` solutions rolled out in MuJoCo, of which
    ``executed`` executed; ``sim_failed`` sim jobs that failed for good, ``sim_pending``
    those still queued or leased, ``sim_time_s`` the rollouts' wall time. ``solvers``:
    the solvers whose results the run holds, ``fake`` whether one is a test solver
    (``common.results.FAKE_SOLVERS``: nothing of it was solved)."""
    run = get_run(conn, run_id)
    counts = dict(
        conn.execute(
            select(nodes.c.status, func.count())
            .where(nodes.c.run_id == run_id)
            .group_by(nodes.c.status)
        ).all()
    )
    jobs_by = {
        (k, s): (n, t or 0.0)
        for k, s, n, t in conn.execute(
            select(jobs.c.kind, jobs.c.status, func.count(), func.sum(jobs.c.solve_time_s))
            .where(jobs.c.run_id == run_id, jobs.c.audit_id.is_(None))
            .group_by(jobs.c.kind, jobs.c.status)
        ).all()
    }
    n_sol, n_ok = conn.execute(
        select(func.count(), func.sum(case((solutions.c.validated, 1), else_=0))).where(
            solutions.c.run_id == run_id
        )
    ).one()
    hits = dict(
        conn.execute(
            select(jobs.c.kind, func.count())
            .where(jobs.c.run_id == run_id, jobs.c.audit_id.is_(None), jobs.c.cached)
            .group_by(jobs.c.kind)
        ).all()
    )
    n_retry, n_retry_ok = conn.execute(
        select(func.count(), func.sum(case((solutions.c.validated, 1), else_=0)))
        .select_from(solutions.join(jobs, jobs.c.id == solutions.c.job_id))
        .where(solutions.c.run_id == run_id, jobs.c.guess_id.is_not(None))
    ).one()
    n_sim, n_executed = conn.execute(
        select(func.count(), func.sum(case((simulations.c.executed, 1), else_=0))).where(
            simulations.c.run_id == run_id
        )
    ).one()
    sim_jobs = {s: n for (k, s), (n, _) in jobs_by.items() if k == JobKind.SIM}
    start = run["started_at"]
    end = run["finished_at"] or (time.time() if start else None)
    used = run_solvers(conn, run_id)
    return {
        "run_id": run_id,
        "scenario": run["scenario"],
        "status": run["status"],
        "reason": run["reason"],
        "iterations": run["iterations_done"],
        "budget": run["iterations"],
        "depth": run["depth"],
        "seed": run["seed"],
        "search_rules": recorded_rules(run["scenario_text"]),
        "expansions_failed": run["expansions_failed"],
        "feasible": counts.get(NodeStatus.FEASIBLE, 0),
        "pruned": counts.get(NodeStatus.INFEASIBLE, 0),
        "jobs_in_flight": sum(n for (_, s), (n, _) in jobs_by.items() if s == JobStatus.LEASED),
        "jobs_queued": sum(n for (_, s), (n, _) in jobs_by.items() if s == JobStatus.QUEUED),
        "jobs_failed": sum(n for (_, s), (n, _) in jobs_by.items() if s == JobStatus.FAILED),
        "solutions": n_sol,
        "validated": int(n_ok or 0),
        "elapsed_s": (end - start) if start else 0.0,
        "kin_time_s": sum(t for (k, _), (_, t) in jobs_by.items() if k == JobKind.KIN),
        "to_time_s": sum(t for (k, _), (_, t) in jobs_by.items() if k == JobKind.TO),
        "use_cache": bool(run["use_cache"]),
        "cache_hits": sum(hits.values()),
        "cache_hits_kin": hits.get(JobKind.KIN, 0),
        "cache_hits_to": hits.get(JobKind.TO, 0),
        "retries": n_retry,
        "retries_validated": int(n_retry_ok or 0),
        "simulate": bool(run["simulate"]),
        "simulated": n_sim,
        "executed": int(n_executed or 0),
        "sim_failed": sim_jobs.get(JobStatus.FAILED, 0),
        "sim_pending": sim_jobs.get(JobStatus.QUEUED, 0) + sim_jobs.get(JobStatus.LEASED, 0),
        "sim_time_s": sum(t for (k, _), (_, t) in jobs_by.items() if k == JobKind.SIM),
        "solvers": used,
        "fake": any(s in FAKE_SOLVERS for s in used),
    }


def run_solvers(conn: Connection, run_id: int) -> list[str]:
    """The solvers whose results a run holds (``nodes.solver``, ``solutions.solver``)."""
    stmt = (
        select(nodes.c.solver)
        .where(nodes.c.run_id == run_id, nodes.c.solver.is_not(None))
        .union(select(solutions.c.solver).where(solutions.c.run_id == run_id))
    )
    return sorted(conn.execute(stmt).scalars())


NOT_SIMULATED = "-"
SIM_PENDING = "pending"
SIM_ERROR = "error"
EXECUTED = "executed"


def sim_verdicts(conn: Connection, run_id: int) -> dict[int, str]:
    """Solution id -> its ``sim`` column: ``executed``, the first failing criterion, or
    for a solution not (yet) simulated ``pending`` (its sim job is open) or ``error`` (it
    failed for good); solutions without a sim job are absent (``NOT_SIMULATED``)."""
    out: dict[int, str] = {}
    stmt = (
        select(jobs.c.solution_id, jobs.c.status)
        .where(jobs.c.run_id == run_id, jobs.c.kind == JobKind.SIM)
        .order_by(jobs.c.id)
    )
    for solution_id, status in conn.execute(stmt).all():
        if status in (JobStatus.QUEUED, JobStatus.LEASED):
            out[solution_id] = SIM_PENDING
        elif status == JobStatus.FAILED:
            out.setdefault(solution_id, SIM_ERROR)
    stmt = (
        select(simulations.c.solution_id, simulations.c.executed, simulations.c.first_failure)
        .where(simulations.c.run_id == run_id)
        .order_by(simulations.c.id)
    )
    for solution_id, executed, first_failure in conn.execute(stmt).all():
        out[solution_id] = EXECUTED if executed else (first_failure or "failed")
    return out


def list_solutions(conn: Connection, run_id: int) -> list[dict]:
    """Solutions of a run, validated first, then by J = J_kin + J_TO (eq. 13). ``executed``:
    the MuJoCo rollout's verdict (None: not simulated); ``sim``: see ``sim_verdicts``;
    ``failures``: the validator's failed checks; ``reason``: why one did not validate
    (``common.results.failure_reason``; None when validated)."""
    get_run(conn, run_id)
    sims = sim_verdicts(conn, run_id)
    stmt = (
        select(
            solutions.c.id,
            solutions.c.node_id,
            solutions.c.validated,
            solutions.c.valid,
            solutions.c.j_res,
            solutions.c.j_jerk,
            solutions.c.j_to,
            solutions.c.durations,
            solutions.c.solve_time_s,
            solutions.c.status,
            solutions.c.failures,
            solutions.c.solver,
            solutions.c.family,
            nodes.c.j_kin,
            nodes.c.prefix,
            solutions.c.trajectory.is_not(None),
            solutions.c.executed,
        )
        .join(nodes, nodes.c.id == solutions.c.node_id)
        .where(solutions.c.run_id == run_id)
    )
    out = []
    for row in conn.execute(stmt).all():
        (
            sid,
            node_id,
            validated,
            valid,
            j_res,
            j_jerk,
            j_to,
            durations,
            solve_time,
            status,
            failures,
            solver,
            family,
            j_kin,
            prefix,
            has_traj,
            executed,
        ) = row
        failures = json.loads(failures or "[]")
        out.append(
            {
                "id": sid,
                "node_id": node_id,
                "validated": bool(validated),
                "valid": bool(valid),
                "j_kin": j_kin,
                "j_res": j_res,
                "j_jerk": j_jerk,
                "j_to": j_to,
                "cost": (j_kin or 0.0) + (j_to or 0.0),
                "durations": json.loads(durations),
                "solve_time_s": solve_time,
                "status": status,
                "failures": failures,
                "reason": None if validated else failure_reason(status, failures),
                "solver": solver,
                "family": family,
                "modes": prefix.split(";"),
                "has_trajectory": bool(has_traj),
                "executed": None if executed is None else bool(executed),
                "sim": sims.get(sid, NOT_SIMULATED),
            }
        )
    out.sort(key=lambda s: (not s["validated"], s["cost"], s["id"]))
    return out


def failed_to_jobs(conn: Connection, run_id: int) -> list[dict]:
    """The run's TO jobs that failed for good, so without a ``solutions`` row (lost
    leases, worker errors; audits' jobs aside): ``job_id``, ``node_id``, ``modes``,
    ``attempts``, ``retry`` (seeded from a sibling) and ``reason`` (``jobs.error``)."""
    stmt = (
        select(
            jobs.c.id, jobs.c.node_id, jobs.c.prefix, jobs.c.attempts, jobs.c.guess_id, jobs.c.error
        )
        .where(
            jobs.c.run_id == run_id,
            jobs.c.kind == JobKind.TO,
            jobs.c.status == JobStatus.FAILED,
            jobs.c.audit_id.is_(None),
        )
        .order_by(jobs.c.id)
    )
    return [
        {
            "job_id": job_id,
            "node_id": node_id,
            "modes": prefix.split(";"),
            "attempts": attempts,
            "retry": guess_id is not None,
            "reason": error,
        }
        for job_id, node_id, prefix, attempts, guess_id, error in conn.execute(stmt).all()
    ]


UNLABELLED = "unlabelled"
"""The family counted for a solutions row written without one (``family`` NULL)."""


def family_counts(conn: Connection, run_id: int) -> dict[str, int]:
    """Validated solutions of a run per behaviour family (``common.families``), most first."""
    get_run(conn, run_id)
    stmt = (
        select(solutions.c.family, func.count())
        .where(solutions.c.run_id == run_id, solutions.c.validated)
        .group_by(solutions.c.family)
    )
    counts = [(family or UNLABELLED, int(n)) for family, n in conn.execute(stmt).all()]
    return dict(sorted(counts, key=lambda fc: (-fc[1], fc[0])))


def tree_by_depth(conn: Connection, run_id: int) -> list[dict]:
    """Per depth: nodes, feasible, pruned (infeasible by (8)), failed, goal-reaching."""
    stmt = (
        select(
            nodes.c.depth,
            func.count(),
            func.sum(case((nodes.c.status == NodeStatus.FEASIBLE, 1), else_=0)),
            func.sum(case((nodes.c.status == NodeStatus.INFEASIBLE, 1), else_=0)),
            func.sum(case((nodes.c.status == NodeStatus.FAILED, 1), else_=0)),
            func.sum(case((nodes.c.goal, 1), else_=0)),
        )
        .where(nodes.c.run_id == run_id, nodes.c.parent_id.is_not(None))
        .group_by(nodes.c.depth)
        .order_by(nodes.c.depth)
    )
    keys = ("depth", "nodes", "feasible", "pruned", "failed", "goal")
    return [dict(zip(keys, map(int, row), strict=True)) for row in conn.execute(stmt).all()]


def solve_times(conn: Connection, run_id: int) -> dict[str, list[float]]:
    """Solver time [s] of every finished job, per kind (``kin``, ``to``; ``sim``: a
    rollout's wall time)."""
    stmt = select(jobs.c.kind, jobs.c.solve_time_s).where(
        jobs.c.run_id == run_id,
        jobs.c.audit_id.is_(None),
        jobs.c.status == JobStatus.DONE,
        jobs.c.solve_time_s.is_not(None),
    )
    out: dict[str, list[float]] = {"kin": [], "to": []}
    for kind, t in conn.execute(stmt).all():
        out.setdefault(kind, []).append(float(t))
    return out


def _has_table(conn: Connection, name: str) -> bool:
    return inspect(conn).has_table(name)


def coordinator_status(conn: Connection) -> dict | None:
    """The lease row as ``status`` shows it: who, where, live or not, and its counters."""
    row = leases.read(conn) if _has_table(conn, "lease") else None
    if row is None:
        return None
    now = time.time()
    return {
        "holder": row["holder"],
        "host": row["host"],
        "pid": row["pid"],
        "purpose": row["purpose"],
        "listen": row["listen"],
        "cluster": row["cluster"],
        "live": leases.is_live(row, now),
        "started_at": row["started_at"],
        "heartbeat_age_s": now - row["heartbeat_at"],
        "released_at": row["released_at"],
        "stale_after_s": row["stale_after_s"],
        "counters": json.loads(row["counters"] or "{}"),
    }


def worker_list(conn: Connection, include_gone: bool = False) -> list[dict]:
    """Workers known to the coordinator holding the database; live ones only, unless
    ``include_gone``. With no live coordinator no worker is reported live."""
    if not _has_table(conn, "workers"):  # a database from before the workers table
        return []
    live = leases.is_live(leases.read(conn) if _has_table(conn, "lease") else None)
    stmt = select(workers).order_by(workers.c.joined_at, workers.c.id)
    out = []
    for row in conn.execute(stmt).mappings():
        w = dict(row)
        if not live and w["status"] == WorkerStatus.LIVE:
            w["status"] = WorkerStatus.UNKNOWN  # its coordinator is gone: nobody watches its token
        if include_gone or w["status"] == WorkerStatus.LIVE:
            out.append(w)
    return out
