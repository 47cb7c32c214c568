"""Coordinator overhead per iteration and iterations/s with 1 vs 2 workers.

1. ``overhead_ms``: one iteration = selection (eq. 17) + kin job row + recording the result
   (child row, backpropagation, run counters), each in its own ``BEGIN IMMEDIATE``
   transaction on a SQLite file, with an in-process instant result (no network):
   median and p90 over all iterations of a 250-iteration scenario 1 run.
2. ``cluster``: real coordinator (router on loopback) + N spawned workers with the
   test-only ``instant`` and ``sleep:0.05`` solvers; iterations/s over a whole run and the
   coordinator process's CPU time per iteration (includes Zenoh threads).

    .venv/bin/python bench/bench_coordinator.py   # writes bench/results/coordinator.json
"""

from __future__ import annotations

import json
import statistics
import tempfile
import time
from pathlib import Path

from cluster_timing import timed_run

from locoman.common.messages import Job
from locoman.common.results import TrajectoryResult
from locoman.common.transport import free_local_endpoint
from locoman.coordinator import store
from locoman.coordinator.owners.run import RunRecorder
from locoman.coordinator.queue.service import Coordinator, submit_run
from locoman.workers import handlers
from locoman.workers.pool import Pool
from locoman.workers.scenarios import w_jerk
from locoman.workers.service import WorkerConfig

OUT = Path(__file__).parent / "results" / "coordinator.json"


def overhead(iterations: int = 250) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        engine = store.open_store(Path(tmp) / "b.db")
        run_id = submit_run(engine, "scenario1", iterations=iterations, seed=0)
        with engine.begin() as conn:
            run = RunRecorder.load(conn, run_id)
        instant = handlers.resolve("instant")
        times = []
        while True:
            t0 = time.perf_counter()
            with engine.begin() as conn:
                row = run.choose(conn)
            if row is None:
                break
            t1 = time.perf_counter()
            job = Job(
                job_id=row.id,
                run_id=run_id,
                kind="kin",
                attempt=1,
                scenario_digest=run.scenario_digest,
                scenario_name=run.scenario_name,
                scenario_text=run.scenario_text,
                prefix=row.prefix,
                configurations=run.warm_start(row),
            )
            res = instant(job, "bench")
            t2 = time.perf_counter()
            with engine.begin() as conn:
                store.finish_job(conn, row.id, "done", solve_time_s=0.0)
                for to_job in run.kin_done(conn, row, res.result):
                    store.finish_job(conn, to_job.id, "done")
                    result = TrajectoryResult(True, True, 0.0, 1.0, [0.5], None)
                    run.to_done(conn, to_job, result.with_j_to(w_jerk(run.scenario)))
            times.append((t1 - t0) + (time.perf_counter() - t2))
        engine.dispose()
    ms = sorted(t * 1e3 for t in times)
    return {
        "iterations": len(ms),
        "median_ms": statistics.median(ms),
        "p90_ms": ms[int(0.9 * len(ms))],
    }


def cluster(workers: int, solver: str, iterations: int) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        ep = free_local_endpoint()
        coord = Coordinator(Path(tmp) / "c.db", ep, f"bench{workers}", pickup_s=0.1).open()
        pool = Pool(
            WorkerConfig(connect=ep, cluster=f"bench{workers}", solver=solver), workers
        ).start()
        try:
            run_id, wall, cpu = timed_run(
                coord, workers,
                lambda: submit_run(coord.engine, "scenario1", iterations=iterations, seed=0),
                step_s=0.01,
            )  # fmt: skip
        finally:
            pool.stop()
            coord.close()
    return {
        "workers": workers,
        "solver": solver,
        "iterations": iterations,
        "wall_s": wall,
        "iterations_per_s": iterations / wall,
        "coordinator_cpu_ms_per_iteration": cpu / iterations * 1e3,
    }


def main() -> None:
    results = {"overhead": overhead(), "cluster": []}
    print(
        f"overhead per iteration (selection + bookkeeping + DB): median "
        f"{results['overhead']['median_ms']:.3f} ms, p90 {results['overhead']['p90_ms']:.3f} ms"
    )
    for solver, iterations in (("instant", 250), ("sleep:0.05", 100)):
        for w in (1, 2):
            r = cluster(w, solver, iterations)
            results["cluster"].append(r)
            print(
                f"{solver:>10} x{w}: {r['iterations_per_s']:.1f} it/s, coordinator CPU "
                f"{r['coordinator_cpu_ms_per_iteration']:.2f} ms/it"
            )
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(results, indent=2))
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
