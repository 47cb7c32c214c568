"""The pruning audit (Table II's false-negative row): full TO solves of pruned prefixes.

A prefix that problem (8) pruned (an ``infeasible`` node) and whose last mode is a goal
mode (``is_goal_mode``) would have had its trajectory optimisation (10) had (8) accepted
it. ``start`` samples N of these *candidates* without replacement (an explicit
``numpy.random.Generator``, PCG64 of ``--seed``; the sample of a run and a seed is
always the same) and queues one ordinary TO job each, marked ``jobs.audit_id`` so the
run's own figures never count it. A job is warm-started like a search's: its robot and
box configurations are the parent's kinematic ones, the last repeated for the pruned
mode (the pruned node has none of its own). Workers solve and validate it as any TO job;
``AuditRecorder`` writes one ``audit_verdicts`` row per job:

- ``false_negative``: the TO converged and the independent validator accepted the
  trajectory (kept in the row): (8) pruned a sequence that is physically feasible;
- ``pruned_rightly``: it did not (the solver's status and the validator's failures kept);
- ``failed``: the job failed for good (no verdict; not counted in the rate).

The false-negative rate is false negatives / answered verdicts, with the 95 % Wilson
score interval (``wilson``; it stays informative at 0 of n). An audit runs through the
same scheduler as a search (``Scheduler.add_audit``; ``coordinator.queue.runner.run_audit``
is the embedded ``locoman audit``) and never reads or writes the shared result cache:
its warm start differs from a search's TO job, so the cache's key would not cover it.
"""

from __future__ import annotations

import math
import time
from typing import Any, NoReturn

import numpy as np
from sqlalchemy import Connection

from locoman.common.errors import ParameterError, StoreError
from locoman.common.messages import Configurations
from locoman.common.modes import Mode, is_goal_mode
from locoman.common.results import KinematicResult, SimulationResult, TrajectoryResult
from locoman.common.scenario_files import parse_scenario, scenario_digest
from locoman.common.statuses import JobKind, RunStatus
from locoman.coordinator import store
from locoman.coordinator.params import check_count, check_seed
from locoman.coordinator.store import audit_rows, codec
from locoman.coordinator.store.cache import RunCache
from locoman.coordinator.store.columns import solution_columns
from locoman.coordinator.store.job_rows import JobRow

AUDITABLE = (RunStatus.DONE, RunStatus.EXHAUSTED)
RUNNING, DONE, STOPPED = "running", "done", "stopped"
FALSE_NEGATIVE, PRUNED_RIGHTLY, FAILED = "false_negative", "pruned_rightly", "failed"
Z_95 = 1.959963984540054  # the standard normal's 97.5 % quantile


def wilson(k: int, n: int, z: float = Z_95) -> tuple[float, float] | None:
    """The Wilson score interval of a binomial proportion k/n; None for n = 0."""
    if n <= 0:
        return None
    p = k / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    # exact at the ends (the formula gives 0 and 1 there, up to rounding)
    return (0.0 if k == 0 else centre - half), (1.0 if k == n else centre + half)


def candidates(conn: Connection, run_id: int, scenario) -> list[dict]:
    """The run's pruned nodes whose last mode is a goal mode and whose parent holds
    kinematic configurations (the warm start), in node-id order."""
    modes: dict[str, Mode] = {}
    out = []
    for row in audit_rows.pruned_rows(conn, run_id):
        if row["mode"] not in modes:
            modes[row["mode"]] = Mode.parse(row["mode"], scenario)
        if is_goal_mode(modes[row["mode"]], scenario):
            out.append(row)
    return out


def start(conn: Connection, run_id: int, count: int, seed: int = 0) -> int:
    """Write an audit of ``count`` sampled candidates of a finished run (its TO jobs and
    empty verdict rows); returns the audit id. Bad input is one ``LocomanError`` line."""
    check_count("--false-negatives", count)
    check_seed(seed)
    run = store.get_run(conn, run_id)
    if run["status"] not in AUDITABLE:
        raise ParameterError(
            f"run {run_id} is {run['status']}; an audit needs a finished run "
            f"({' or '.join(AUDITABLE)})"
        )
    scenario = parse_scenario(run["scenario_text"], source=run["scenario"])
    pool = candidates(conn, run_id, scenario)
    rng = np.random.Generator(np.random.PCG64(seed))
    picked = sorted(rng.choice(len(pool), size=min(count, len(pool)), replace=False).tolist())
    now = time.time()
    audit_id = audit_rows.insert_audit(
        conn,
        run_id=run_id,
        seed=seed,
        requested=count,
        candidates=len(pool),
        status=RUNNING,
        created_at=now,
    )
    for k in picked:
        node = pool[k]
        job = store.insert_job(
            conn, run_id, node["id"], JobKind.TO, node["prefix"], audit_id=audit_id
        )
        audit_rows.insert_verdict(conn, audit_id, node["id"], job.id, node["prefix"])
    return audit_id


class AuditRecorder:
    """One audit as the owner of its TO jobs (``coordinator.owners.owner.JobOwner``):
    scenario, warm starts, the cache (off), and the verdict rows."""

    def __init__(self, audit: dict, run: dict, warm: dict[int, Configurations]) -> None:
        self.audit_id: int = audit["id"]
        self.run_id: int = run["id"]
        self.scenario = parse_scenario(run["scenario_text"], source=run["scenario"])
        self.scenario_name: str = run["scenario"]
        self.scenario_text: str = run["scenario_text"]
        self.scenario_digest = scenario_digest(self.scenario_text)
        # off: an audit's warm start is not a search's, so its results share no key
        self.cache = RunCache({**run, "use_cache": False}, self.scenario)
        self._warm = warm  # job id -> configurations
        self.pending = len(warm)

    @classmethod
    def load(cls, conn: Connection, audit_id: int) -> AuditRecorder:
        """An audit's unanswered jobs and their warm starts, from the rows."""
        audit = audit_rows.get_audit(conn, audit_id)
        if audit is None:
            raise StoreError(f"unknown audit {audit_id}")
        warm = {}
        for job_id, blob in audit_rows.unanswered(conn, audit_id):
            configs = list(codec.decode_configurations(blob))
            warm[job_id] = [*configs, configs[-1]]  # the pruned mode starts where c_{d-1} ends
        return cls(audit, store.get_run(conn, audit["run_id"]), warm)

    # ------------------------------------------------------------ what the scheduler reads
    @property
    def finished(self) -> bool:
        return self.pending == 0

    def warm_start(self, job: JobRow) -> Configurations:
        return self._warm[job.id]

    def guess(self, conn: Connection, job: JobRow) -> None:
        """An audit solves every pruned prefix from its own configurations: no guess."""
        return None

    def plan(self, conn: Connection, job: JobRow) -> None:
        return _no_jobs_of(self, job.kind)

    def choose(self, conn: Connection) -> None:
        """An audit's jobs are all queued by ``start``: it never chooses a new one."""
        return None

    def close(self, conn: Connection) -> None:
        """Every verdict is in: the audit is ``done``."""
        audit_rows.set_status(conn, self.audit_id, DONE)

    # ------------------------------------------------------------ results -> verdicts
    def to_done(self, conn: Connection, job: JobRow, result: TrajectoryResult) -> list[JobRow]:
        """A TO result: the verdict (false negative iff validated) and its figures, the
        ``solutions`` columns of the same names (``columns.solution_columns``). No new
        jobs."""
        columns = solution_columns(result).items()
        values = {k: v for k, v in columns if k in audit_rows.VERDICT_COLUMNS}
        if not result.validated:
            values["trajectory"] = None  # kept for a false negative only
        verdict = FALSE_NEGATIVE if result.validated else PRUNED_RIGHTLY
        self._verdict(conn, job, verdict=verdict, **values)
        return []

    def to_failed(self, conn: Connection, job: JobRow, reason: str) -> None:
        """A TO job failed for good: no verdict (``failed``), not counted in the rate."""
        self._verdict(conn, job, verdict=FAILED, reason=reason)

    def kin_done(self, conn: Connection, job: JobRow, result: KinematicResult) -> list[JobRow]:
        return _no_jobs_of(self, job.kind)

    def kin_failed(self, conn: Connection, job: JobRow, reason: str) -> None:
        _no_jobs_of(self, job.kind)

    def sim_done(self, conn: Connection, job: JobRow, result: SimulationResult) -> list[JobRow]:
        return _no_jobs_of(self, job.kind)

    def sim_failed(self, conn: Connection, job: JobRow, reason: str) -> None:
        _no_jobs_of(self, job.kind)

    def _verdict(self, conn: Connection, job: JobRow, **values: Any) -> None:
        if audit_rows.write_verdict(conn, job.id, **values):
            self.pending -= 1
            self._warm.pop(job.id, None)


def _no_jobs_of(audit: AuditRecorder, kind: str) -> NoReturn:
    raise TypeError(f"audit {audit.audit_id} queues TO jobs only, never a {kind} job")


def stop(conn: Connection, audit_id: int, reason: str) -> None:
    """An audit interrupted before its last verdict: ``stopped``, its open jobs failed."""
    audit_rows.stop(conn, audit_id, RUNNING, STOPPED, reason)


def summary(conn: Connection, audit_id: int) -> dict:
    """An audit's figures: counts per verdict, the FN rate and its 95 % interval."""
    audit = audit_rows.get_audit(conn, audit_id)
    if audit is None:
        raise StoreError(f"unknown audit {audit_id}")
    counts, solve = audit_rows.verdict_counts(conn, audit_id)
    fn, right = counts.get(FALSE_NEGATIVE, 0), counts.get(PRUNED_RIGHTLY, 0)
    answered = fn + right
    return {
        "audit_id": audit["id"],
        "run_id": audit["run_id"],
        "seed": audit["seed"],
        "status": audit["status"],
        "requested": audit["requested"],
        "candidates": audit["candidates"],
        "sampled": sum(counts.values()),
        "audited": answered,
        "false_negatives": fn,
        "pruned_rightly": right,
        "failed_jobs": counts.get(FAILED, 0),
        "pending": counts.get(None, 0),
        "false_negative_rate": fn / answered if answered else None,
        "interval_95": list(wilson(fn, answered)) if answered else None,
        "solve_time_s": solve,
    }


def verdicts(conn: Connection, audit_id: int) -> list[dict]:
    """The verdict rows of an audit (without trajectories), in job order."""
    return audit_rows.verdict_rows(conn, audit_id)


def latest_audit(conn: Connection, run_id: int) -> dict | None:
    """The summary of the run's newest ``done`` audit, or None."""
    audit_id = audit_rows.latest(conn, run_id, DONE)
    return None if audit_id is None else summary(conn, audit_id)


def describe(out: dict) -> str:
    """One line of a summary: what was audited and the FN rate with its 95 % interval."""
    head = (
        f"audit {out['audit_id']} of run {out['run_id']}: {out['audited']} of "
        f"{out['candidates']} pruned goal prefixes audited (seed {out['seed']}, "
        f"{out['failed_jobs']} failed jobs)"
    )
    if not out["audited"]:
        return f"{head}; no false-negative rate"
    low, high = out["interval_95"]
    return (
        f"{head}; {out['false_negatives']} false negatives, rate "
        f"{out['false_negative_rate']:.4f} (95 % Wilson interval {low:.4f}..{high:.4f})"
    )
