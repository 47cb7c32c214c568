"""Table II reproduction: full searches with real solvers, statistics per run and median.

Each repeat runs ``locoman run`` (embedded coordinator + W spawned workers, real
Zenoh on loopback, a fresh SQLite file) and reads Table II's metrics back with SQL:
validated TO solutions, time to first validated solution, time per solution, total
time, kinematic and TO solve times. With ``--false-negatives N`` it also runs the
pruning audit (``coordinator.owners.audit``, ``locoman audit``) of up to N goal-reaching
prefixes that problem (8) pruned: the fraction whose trajectory optimisation (10)
converges and validates, with its 95 % interval. ``bench_table2.py`` builds Table II
from these figures over seeds.

    .venv/bin/python bench/bench_search.py [--scenario scenario1] [--iterations 250]
        [--workers 2] [--repeats 1] [--seed 0] [--false-negatives 0]
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

from locoman.coordinator.queue.runner import run_audit, run_embedded
from locoman.coordinator.store import make_engine

_RUN_JOBS = (
    "FROM jobs WHERE run_id = :r AND audit_id IS NULL"  # a pruning audit's are not the run's
)
METRICS_SQL = {
    "validated": "SELECT count(*) FROM solutions WHERE run_id = :r AND validated",
    "to_solves": "SELECT count(*) FROM solutions WHERE run_id = :r",
    "first_solution_s": (
        "SELECT min(s.created_at) - (SELECT started_at FROM runs WHERE id = :r) "
        "FROM solutions s WHERE s.run_id = :r AND s.validated"
    ),
    "total_s": "SELECT finished_at - started_at FROM runs WHERE id = :r",
    "kin_total_s": f"SELECT sum(solve_time_s) {_RUN_JOBS} AND kind = 'kin'",
    "kin_avg_s": f"SELECT avg(solve_time_s) {_RUN_JOBS} AND kind = 'kin'",
    "to_total_s": f"SELECT sum(solve_time_s) {_RUN_JOBS} AND kind = 'to'",
    "to_avg_s": f"SELECT avg(solve_time_s) {_RUN_JOBS} AND kind = 'to'",
    "feasible_nodes": "SELECT count(*) FROM nodes WHERE run_id = :r AND status = 'feasible'",
    "pruned_nodes": "SELECT count(*) FROM nodes WHERE run_id = :r AND status = 'infeasible'",
}


def metrics(db: Path, run_id: int) -> dict:
    from sqlalchemy import text

    engine = make_engine(db, readonly=True)
    with engine.connect() as conn:
        out = {k: conn.execute(text(q), {"r": run_id}).scalar() for k, q in METRICS_SQL.items()}
    engine.dispose()
    ended = out["validated"] and out["total_s"] is not None  # None: stopped, not finished
    out["time_per_solution_s"] = out["total_s"] / out["validated"] if ended else None
    return out


def false_negatives(db: Path, run_id: int, limit: int, seed: int, workers: int | None) -> dict:
    """The pruning audit (``coordinator.owners.audit``) of up to ``limit`` pruned goal prefixes."""
    out = run_audit(db, run_id, limit, seed, workers=workers)
    out.pop("verdicts")
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="scenario1")
    ap.add_argument("--iterations", type=int, default=None)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--false-negatives", type=int, default=0)
    args = ap.parse_args()
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.repeats):
            db = Path(tmp) / f"run{k}.db"
            t0 = time.perf_counter()
            summary = run_embedded(
                args.scenario,
                iterations=args.iterations,
                seed=args.seed + k,
                workers=args.workers,
                db=db,
            )
            row = {
                "seed": args.seed + k,
                "wall_s": time.perf_counter() - t0,
                "workers": summary["workers"],
                "iterations": summary["iterations"],
                **metrics(db, summary["run_id"]),
            }
            if args.false_negatives:
                row["false_negatives"] = false_negatives(
                    db, summary["run_id"], args.false_negatives, args.seed + k, args.workers
                )
            best = [s for s in summary.get("solution_list", []) if s["validated"]][:5]
            row["best"] = [s["modes"] for s in best]  # list_solutions order: best J first
            runs.append(row)
            print(json.dumps({k: v for k, v in row.items() if k != "best"}))
    keys = [k for k in METRICS_SQL if k != "to_solves"] + ["time_per_solution_s", "wall_s"]
    med = {}
    for key in keys:
        values = [r[key] for r in runs if r.get(key) is not None]
        med[key] = statistics.median(values) if values else None
    print(f"\n{args.scenario}: {args.repeats} run(s), medians")
    for key, value in med.items():
        print(f"  {key:>22}: {value if value is None else round(value, 3)}")
    out = Path(__file__).parent / "results" / f"search_{args.scenario}.json"
    out.write_text(json.dumps({"args": vars(args), "median": med, "runs": runs}, indent=1))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
