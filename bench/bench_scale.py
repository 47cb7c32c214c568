"""Does the search keep many workers busy? Trace replay with 1..256 workers.

For each recorded search database (``--trace DB``: a real run's nodes, jobs and
solutions) and each worker count N, the real coordinator (in this process, a Zenoh router
on 127.0.0.1) runs the recorded run's scenario text, iterations, depth, β and seed again
(``--no-cache``) with N workers of the ``replay:TRACE,speed=X`` test solver
(``workers.replay``: every job answered from the recording after its recorded solve time
/ X). TRACE is the database's trace file (``coordinator.trace.write_trace``: every run's
answers), written once per database into a temporary folder. Workers are processes up to
``--max-processes`` (default 8, ~100 MB each); above that each process runs
N / processes workers as threads (``--sessions``, one Zenoh session and one job at a
time each), so every worker is a distinct Zenoh client.

Per run: wall time (submit -> run finished), speed-up and parallel efficiency against the
same trace's 1-worker wall time (when 1 is among the counts), worker utilisation (the
jobs' replayed solve time / (N × wall)) and busy workers (replayed time / wall),
validated solutions and the time to the first, coordinator CPU per job
(``time.process_time`` of this process: the coordinator and its Zenoh threads, not the
worker processes), dispatch latency p50/p99 (``jobs.leased_at − jobs.created_at``), a
worker's idle gap p50/p99 (its next ``leased_at`` − its previous job's ``finished_at``:
the coordinator's turnaround from recording a result to the worker's next job), the
database size; in the JSON also the longest replayed job, the last lease after the
start and the tail from it to the end of the run [s]. Medians over ``--repeats``; JSON in
bench/results/scale_<scenario>_x<speed>.json with the date, commit and command.

    .venv/bin/python bench/bench_scale.py --trace /tmp/t2db/scenario2-…-seed0.db \
        --workers 1,2,8,32 --speed 30
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import math
import os
import signal
import sqlite3
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from cluster_timing import timed_run

from locoman.common.transport import free_local_endpoint
from locoman.coordinator import params
from locoman.coordinator.queue.service import Coordinator, submit_run
from locoman.coordinator.trace import write_trace
from locoman.workers.pool import Pool
from locoman.workers.service import WorkerConfig

RESULTS = Path(__file__).parent / "results"
COUNTS = (1, 2, 4, 8, 16, 32, 64, 128, 256)


def recorded_run(db: Path) -> dict:
    """The first run of a recorded database: its scenario text and search parameters."""
    conn = sqlite3.connect(f"{db.resolve().as_uri()}?mode=ro", uri=True)
    try:
        row = conn.execute(
            "SELECT scenario, scenario_text, iterations, depth, beta, seed, "
            "finished_at - started_at FROM runs ORDER BY id LIMIT 1"
        ).fetchone()
    finally:
        conn.close()
    keys = ("scenario", "text", "iterations", "depth", "beta", "seed", "recorded_wall_s")
    return dict(zip(keys, row, strict=True))


def split(n: int, max_processes: int) -> tuple[int, int]:
    """(processes, sessions per process) for n workers: the most processes <= the cap
    that divide n."""
    p = max(d for d in range(1, min(n, max_processes) + 1) if n % d == 0)
    return p, n // p


def measure(trace: Path, rec: dict, n: int, speed: float, max_processes: int) -> dict:
    """One replayed run with n workers answering from the trace file ``trace``; its
    figures (see the module docstring)."""
    with tempfile.TemporaryDirectory() as tmp:
        scenario = Path(tmp) / f"{rec['scenario']}.toml"
        scenario.write_text(rec["text"], encoding="utf-8")
        p = params.run_params(scenario, rec["iterations"], rec["depth"], rec["seed"], rec["beta"])
        ep, cluster, db = free_local_endpoint(), f"scale{n}", Path(tmp) / "r.db"
        coord = Coordinator(db, ep, cluster, pickup_s=0.1).open()
        processes, sessions = split(n, max_processes)
        solver = f"replay:{trace},speed={speed:g}"
        config = WorkerConfig(connect=ep, cluster=cluster, solver=solver, sessions=sessions)
        pool = Pool(config, processes).start()
        try:
            run_id, wall, cpu = timed_run(
                coord, n, lambda: submit_run(coord.engine, p, use_cache=False),
                join_timeout_s=120 + n,
            )  # fmt: skip
        finally:
            pool.stop()
            coord.close()
        out = read_run(db, run_id, speed)
        size = sum(f.stat().st_size for f in Path(tmp).glob("r.db*"))
    jobs = out.pop("jobs")
    prefixes = out.pop("prefixes")
    return {
        "prefixes": prefixes,
        "workers": n,
        "processes": processes,
        "sessions_per_process": sessions,
        "wall_s": wall,
        "replayed_work_s": out["replayed_s"],
        "utilisation": out["replayed_s"] / (n * wall),
        "busy_workers": out.pop("replayed_s") / wall,
        "coordinator_cpu_s": cpu,
        "coordinator_cpu_ms_per_job": cpu / jobs * 1e3,
        "jobs": jobs,
        "db_bytes": size,
        **out,
    }


def read_run(db: Path, run_id: int, speed: float) -> dict:
    conn = sqlite3.connect(f"{db.resolve().as_uri()}?mode=ro", uri=True)
    try:
        started, ended = conn.execute(
            "SELECT started_at, finished_at FROM runs WHERE id = ?", (run_id,)
        ).fetchone()
        last = conn.execute(
            "SELECT MAX(leased_at) FROM jobs WHERE run_id = ?", (run_id,)
        ).fetchone()[0]
        rows = conn.execute(
            "SELECT kind, leased_at - created_at, solve_time_s, prefix FROM jobs WHERE run_id = ?",
            (run_id,),
        ).fetchall()
        leases = conn.execute(
            "SELECT worker, leased_at, finished_at FROM jobs WHERE run_id = ? AND worker "
            "IS NOT NULL AND leased_at IS NOT NULL AND finished_at IS NOT NULL "
            "ORDER BY worker, leased_at",
            (run_id,),
        ).fetchall()
        first = conn.execute(
            "SELECT MIN(created_at), COUNT(*) FROM solutions WHERE run_id = ? AND validated",
            (run_id,),
        ).fetchone()
    finally:
        conn.close()
    lat = sorted(r[1] for r in rows if r[1] is not None)
    gaps = sorted(b[1] - a[2] for a, b in zip(leases, leases[1:], strict=False) if a[0] == b[0])
    return {
        "prefixes": {r[3] for r in rows if r[0] == "kin"},
        "jobs": len(rows),
        "kin_jobs": sum(r[0] == "kin" for r in rows),
        "to_jobs": sum(r[0] == "to" for r in rows),
        "replayed_s": sum((r[2] or 0.0) for r in rows) / speed,
        "longest_job_s": max((r[2] or 0.0) for r in rows) / speed,
        "last_lease_s": last - started,
        "tail_s": ended - last,
        "validated": first[1],
        "first_solution_s": None if first[0] is None else first[0] - started,
        "dispatch_p50_ms": _ms(lat, 0.5),
        "dispatch_p99_ms": _ms(lat, 0.99),
        "idle_gap_p50_ms": _ms(gaps, 0.5),
        "idle_gap_p99_ms": _ms(gaps, 0.99),
    }


def _ms(sorted_s: list[float], q: float) -> float | None:
    """The q-quantile [ms] of sorted values [s] (nearest rank); None when empty."""
    if not sorted_s:
        return None
    return 1e3 * sorted_s[min(len(sorted_s) - 1, max(0, math.ceil(q * len(sorted_s)) - 1))]


def median_row(rows: list[dict], serial: set[str] | None) -> dict:
    """The median of repeated rows; ``off_serial_jobs`` against the serial run's
    prefixes (the median over repeats; None without a 1-worker run)."""
    offs = [len(r["prefixes"] - serial) if serial is not None else None for r in rows]
    rows = [{k: v for k, v in r.items() if k != "prefixes"} for r in rows]
    out = dict(rows[0])
    for k, v in rows[0].items():
        if isinstance(v, float) and k != "workers":
            vals = [r[k] for r in rows if r[k] is not None]
            out[k] = statistics.median(vals) if vals else None
    out["repeats"] = len(rows)
    out["off_serial_jobs"] = None if serial is None else statistics.median(offs)
    return out


def commit() -> str:
    try:
        return subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=Path(__file__).parent,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def fmt(r: dict) -> str:
    first = "-" if r["first_solution_s"] is None else f"{r['first_solution_s']:.1f}"
    off = "-" if r["off_serial_jobs"] is None else f"{r['off_serial_jobs']:g}"
    return (
        f"{r['workers']:>4} {r['processes']:>3}x{r['sessions_per_process']:<3} "
        f"{r['wall_s']:8.1f} {r['speedup']:6.2f} {r['efficiency']:5.2f} "
        f"{r['utilisation']:5.2f} {r['busy_workers']:6.2f} {r['validated']:>4} {first:>7} "
        f"{r['coordinator_cpu_ms_per_job']:7.2f} {r['dispatch_p50_ms']:7.1f} "
        f"{r['dispatch_p99_ms']:8.1f} {r['idle_gap_p50_ms']:7.1f} {r['idle_gap_p99_ms']:8.1f} "
        f"{r['db_bytes'] / 1e6:6.1f} {off:>5}"
    )


HEADER = (
    "   N  proc     wall[s] speed-up eff  util   busy  val first[s] cpu/job[ms] "
    "disp p50 p99[ms]  gap p50 p99[ms] DB[MB]   off"
)


def _interrupt(_signum: int, _frame: object) -> None:
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trace", action="append", required=True, help="a recorded search DB")
    ap.add_argument("--workers", default=",".join(map(str, COUNTS)), help="counts, e.g. 1,2,8")
    ap.add_argument("--speed", type=float, default=30.0, help="replay speed (time / X)")
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--max-processes", type=int, default=8)
    args = ap.parse_args(argv)
    signal.signal(signal.SIGTERM, _interrupt)  # stop the workers on the way out
    counts = [int(x) for x in args.workers.split(",")]
    for trace in map(Path, args.trace):
        rec = recorded_run(trace)
        with tempfile.TemporaryDirectory() as tmp:
            trace_file = Path(tmp) / f"{trace.stem}.trace"
            write_trace(trace, trace_file)
            rows = run_counts(trace.name, trace_file, rec, counts, args)
        out = RESULTS / f"scale_{rec['scenario']}_x{args.speed:g}.json"
        out.parent.mkdir(parents=True, exist_ok=True)
        doc = {
            "date": dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
            "commit": commit(),
            "command": " ".join([Path(sys.executable).name, *sys.argv]),
            "trace": str(trace),
            "recorded": {k: v for k, v in rec.items() if k != "text"},
            "speed": args.speed,
            "cpu_count": os.cpu_count(),
            "rows": rows,
        }
        out.write_text(json.dumps(doc, indent=2))
        print(f"wrote {out}", flush=True)


def run_counts(
    name: str, trace_file: Path, rec: dict, counts: list[int], args: argparse.Namespace
) -> list[dict]:
    """The rows of one recorded database: a replayed run per worker count (medians)."""
    print(
        f"{name}: {rec['scenario']}, {rec['iterations']} iterations, recorded wall "
        f"{rec['recorded_wall_s']:.0f} s; replay speed {args.speed:g}\n{HEADER}",
        flush=True,
    )
    rows: list[dict] = []
    serial: set[str] | None = None
    for n in counts:
        reps = [
            measure(trace_file, rec, n, args.speed, args.max_processes) for _ in range(args.repeats)
        ]
        if n == 1:
            serial = set().union(*(r["prefixes"] for r in reps))
        r = median_row(reps, serial)
        base = rows[0]["wall_s"] if rows and rows[0]["workers"] == 1 else None
        base = r["wall_s"] if n == 1 else base
        r["speedup"] = base / r["wall_s"] if base else float("nan")
        r["efficiency"] = r["speedup"] / n
        r["speedup_bound"] = base / r["longest_job_s"] if base else None
        rows.append(r)
        print(fmt(r), flush=True)
    return rows


if __name__ == "__main__":
    main()
