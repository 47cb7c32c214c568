"""``locoman run``: the embedded default — a local coordinator plus W spawned workers.

Everything is checked before the database is opened (scenario, parameters, solver),
so a bad ``run`` changes nothing. The coordinator runs in this process with the
database's lease (``owned_only``: it advances only the run it submits, never another
run of the same database), listening on a free loopback port (cluster name unique to
this process); the workers are ``spawn``-ed processes of kind ``any``, respawned if one
dies. The run is submitted, stepped until it finishes, summarised, and everything is
stopped (also on Ctrl-C: the run stays ``running`` in the database and a later
``locoman coordinator`` on the same database resumes it). ``run_audit`` (``locoman
audit``) drives a pruning audit (``coordinator.owners.audit``) the same way.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

from locoman.common.errors import LocomanError
from locoman.common.transport import free_local_endpoint
from locoman.coordinator import params, reports
from locoman.coordinator.owners import audit
from locoman.coordinator.queue.service import Coordinator, submit_run
from locoman.workers.pool import Pool
from locoman.workers.service import WorkerConfig

PROGRESS_PERIOD_S = 0.5


@contextmanager
def embedded(
    db: str | Path | None, workers: int | None, solver: str, purpose: str
) -> Iterator[tuple[Coordinator, Pool]]:
    """A coordinator in this process (the database's lease, ``owned_only``, a free
    loopback port, a cluster name of its own) and a pool of W ``spawn``-ed workers of
    kind ``any`` (not started yet); both stopped on exit."""
    endpoint, cluster = free_local_endpoint(), f"run-{os.getpid()}"
    pool = Pool(
        WorkerConfig(
            connect=endpoint, cluster=cluster, kind="any", solver=solver, log_level="WARNING"
        ),
        count=workers,
    )
    coordinator = Coordinator(db, endpoint, cluster, owned_only=True, purpose=purpose)
    coordinator.open()
    try:
        yield coordinator, pool
    finally:
        pool.stop()
        coordinator.close()


def drive(
    coordinator: Coordinator,
    pool: Pool,
    done: Callable[[], bool],
    report: Callable[[], dict],
    on_progress: Callable[[dict], None] | None,
    timeout_s: float | None,
    what: str,
    time_limit_s: float | None = None,
) -> bool:
    """Start the workers and step the coordinator until ``done()``; ``report()`` goes to
    ``on_progress`` every ``PROGRESS_PERIOD_S`` and once at the end. ``time_limit_s``:
    stop quietly after that many seconds (returns False; ``timeout_s`` is an error)."""
    pool.start()
    started = time.monotonic()
    last = 0.0
    finished = True
    while not done():
        coordinator.step(0.05)
        now = time.monotonic()
        if on_progress is not None and now - last >= PROGRESS_PERIOD_S:
            last = now
            on_progress(report())
        if pool.check() == 0:
            raise LocomanError("every worker process exited; see their messages above")
        if timeout_s is not None and now - started > timeout_s:
            raise LocomanError(f"{what} did not finish within {timeout_s} s")
        if time_limit_s is not None and now - started > time_limit_s:
            finished = False
            break
    if on_progress is not None:
        on_progress(report())
    return finished


def run_embedded(
    scenario: str | Path,
    iterations: int | None = None,
    seed: int | None = None,
    depth: int | None = None,
    workers: int | None = None,
    db: str | Path | None = None,
    solver: str = "real",
    on_progress: Callable[[dict], None] | None = None,
    timeout_s: float | None = None,
    use_cache: bool = True,
    search: dict[str, str | bool | None] | None = None,
    simulate: bool = False,
    time_limit_s: float | None = None,
) -> dict:
    """Run one search end to end; returns the summary (progress + solutions).
    ``use_cache`` False (``--no-cache``): every job is solved, nothing is cached;
    ``search``: ``[search]`` rules instead of the file's (``params.run_params``);
    ``simulate`` (``--simulate``): every validated solution is also rolled out in MuJoCo
    (a sim job), and the run ends when the last rollout is in; ``time_limit_s``
    (``--time-limit``): the search stops after that many seconds of wall time, the run
    stays ``running`` (resumable, like Ctrl-C) and the summary's ``stopped`` says so."""
    run = params.run_params(scenario, iterations, depth, seed, **(search or {}))
    with embedded(db, workers, solver, "locoman run") as (coordinator, pool):
        run_id = submit_run(coordinator.engine, run, use_cache=use_cache, simulate=simulate)
        if not coordinator.adopt(run_id):
            with coordinator.engine.begin() as conn:
                raise LocomanError(reports.progress(conn, run_id)["reason"])
        finished = drive(
            coordinator,
            pool,
            lambda: run_id in coordinator.scheduler.finished,
            lambda: status(coordinator, run_id),
            on_progress,
            timeout_s,
            f"run {run_id}",
            time_limit_s,
        )
        summary = status(coordinator, run_id)
        summary["stopped"] = None if finished else f"time limit {time_limit_s:g} s"
        if not finished:
            summary["reason"] = (
                f"stopped at the time limit ({time_limit_s:g} s); the run resumes with "
                "`locoman coordinator` on the same --db"
            )
        with coordinator.engine.begin() as conn:
            summary["solution_list"] = reports.list_solutions(conn, run_id)
        summary["workers"] = pool.count
        summary["scheduler"] = dict(coordinator.scheduler.stats)
        return summary


def run_audit(
    db: str | Path | None,
    run_id: int,
    count: int,
    seed: int = 0,
    workers: int | None = None,
    solver: str = "real",
    on_progress: Callable[[dict], None] | None = None,
    timeout_s: float | None = None,
) -> dict:
    """``locoman audit``: the full TO of ``count`` pruned goal prefixes of a finished
    run (``coordinator.owners.audit``), solved by W embedded workers; returns the audit's
    summary with its verdicts. Interrupted, the audit is ``stopped`` (its open jobs
    failed) and the verdicts so far stay."""
    with embedded(db, workers, solver, "locoman audit") as (coordinator, pool):
        with coordinator.lease.begin() as conn:
            audit_id = audit.start(conn, run_id, count, seed)

        def report() -> dict:
            with coordinator.engine.begin() as conn:
                return audit.summary(conn, audit_id)

        try:
            with coordinator.engine.begin() as conn:
                recorder = audit.AuditRecorder.load(conn, audit_id)
            coordinator.scheduler.add_audit(recorder)
            drive(
                coordinator,
                pool,
                lambda: audit_id in coordinator.scheduler.finished_audits,
                report,
                on_progress,
                timeout_s,
                f"audit {audit_id}",
            )
        except BaseException as exc:
            with coordinator.lease.begin() as conn:
                audit.stop(conn, audit_id, f"stopped: {type(exc).__name__}")
            raise
        with coordinator.engine.begin() as conn:
            out = audit.summary(conn, audit_id)
            out["verdicts"] = audit.verdicts(conn, audit_id)
        out["workers"] = pool.count
        return out


def status(coordinator: Coordinator, run_id: int) -> dict:
    with coordinator.engine.begin() as conn:
        return reports.progress(conn, run_id)
