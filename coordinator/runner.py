"""``locoman run``: the embedded default — a local coordinator plus W spawned workers.

Everything is checked before the database is opened (scenario, parameters, solver),
so a bad ``run`` changes nothing. The coordinator runs in this process with the
database's lease (``owned_only``: it advances only the run it submits, never another
run of the same database), listening on a free loopback port (cluster name unique to
this process); the workers are ``spawn``-ed processes of kind ``any``, respawned if one
dies. The run is submitted, stepped until it finishes, summarised, and everything is
stopped (also on Ctrl-C: the run stays ``running`` in the database and a later
``locoman coordinator`` on the same database resumes it).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from pathlib import Path

from common.errors import LocomanError
from common.transport import free_local_endpoint
from coordinator import params, reports
from coordinator.service import Coordinator, submit_run
from workers.pool import Pool
from workers.service import WorkerConfig

PROGRESS_PERIOD_S = 0.5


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
) -> dict:
    """Run one search end to end; returns the summary (progress + solutions).
    ``use_cache`` False (``--no-cache``): every job is solved, nothing is cached."""
    run = params.run_params(scenario, iterations, depth, seed)
    endpoint = free_local_endpoint()
    cluster = f"run-{os.getpid()}"
    pool = Pool(
        WorkerConfig(
            connect=endpoint, cluster=cluster, kind="any", solver=solver, log_level="WARNING"
        ),
        count=workers,
    )
    coordinator = Coordinator(db, endpoint, cluster, owned_only=True, purpose="locoman run")
    coordinator.open()
    try:
        run_id = submit_run(coordinator.engine, run, use_cache=use_cache)
        if not coordinator.adopt(run_id):
            with coordinator.engine.begin() as conn:
                raise LocomanError(reports.progress(conn, run_id)["reason"])
        pool.start()
        started = time.monotonic()
        last = 0.0
        while run_id not in coordinator.scheduler.finished:
            coordinator.step(0.05)
            now = time.monotonic()
            if on_progress is not None and now - last >= PROGRESS_PERIOD_S:
                last = now
                on_progress(status(coordinator, run_id))
            if pool.check() == 0:
                raise LocomanError("every worker process exited; see their messages above")
            if timeout_s is not None and now - started > timeout_s:
                raise LocomanError(f"run {run_id} did not finish within {timeout_s} s")
        summary = status(coordinator, run_id)
        if on_progress is not None:
            on_progress(summary)
        with coordinator.engine.begin() as conn:
            summary["solution_list"] = reports.list_solutions(conn, run_id)
        summary["workers"] = pool.count
        summary["scheduler"] = dict(coordinator.scheduler.stats)
        return summary
    finally:
        pool.stop()
        coordinator.close()


def status(coordinator: Coordinator, run_id: int) -> dict:
    with coordinator.engine.begin() as conn:
        return reports.progress(conn, run_id)
