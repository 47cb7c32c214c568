"""Benchmark of the early stop of problem (10): re-solve a run's recorded solves, judge a rule.

``collect DB OUT.json`` re-solves every trajectory-optimisation solve recorded in a
search database (``solutions`` joined to ``nodes`` for the prefix and the kinematic
configurations c_0..c_K, and to ``jobs`` for ``guess_id``) with today's solver, the
function the worker calls (``workers.trajopt.solve_sequence``), always from the
kinematic warm start (a solve the search warm-started from a sibling's trajectory,
``jobs.guess_id`` set, may therefore end differently: the output says which). Per
solve it writes the recorded and the new status, validated, iterations and solver time
[s], and the per-iterate violation histories of every phase (``timings``
``*_violation``, ``common.results.HISTORY_KEYS``). The failed recorded solves go first;
the file is rewritten after each solve, so an interrupted run keeps what it did.
``--limit N`` stops after N solves; ``--validated`` re-solves only the validated ones
(a scene's false-stop check). The early stop (``stall.early_fires``) is off
while collecting: the rule is judged on the histories the other rules leave;
``--early`` keeps it on, to measure the solves it stops.

``rule OUT.json [...]`` evaluates ``stall.early_stop_at`` offline on the collected
phase-1 histories (the phase it watches: every first attempt and every fallback; a stop
there is a verdict) and
writes ``bench/results/early_stop_rule.json``: false stops (validated re-solves the rule
would stop: must be 0), the margin (the validated histories' worst ratio of the last
window's best to the best before it, where the rule looks, against its factor), the
failed re-solves it stops, where
(iteration, estimated time: solver time per iterate of that phase × iterates), and the
median failed-solve time before and after.

Run: ``nice -n 10 .venv/bin/python bench/bench_early_stop.py collect
/tmp/run/scenario1.db bench/results/early_stop_histories_s1.json`` then
``.venv/bin/python bench/bench_early_stop.py rule bench/results/early_stop_histories_s*.json``.
"""

from __future__ import annotations

import argparse
import json
import sqlite3
import statistics
import sys
import time
from pathlib import Path

from locoman.common.modes import Prefix
from locoman.common.results import HISTORY_KEYS
from locoman.common.scenario_files import parse_scenario
from locoman.coordinator.store.codec import decode_configurations

ROWS = """
SELECT s.id, s.validated, s.iterations, s.solve_time_s, s.status, s.solver, s.timings,
       n.prefix, n.configurations, j.guess_id, r.scenario, r.scenario_text
FROM solutions s JOIN nodes n ON n.id = s.node_id JOIN jobs j ON j.id = s.job_id
JOIN runs r ON r.id = s.run_id ORDER BY s.validated, s.id
"""


def _records(db: str) -> list[sqlite3.Row]:
    """The recorded solves, failed ones first."""
    con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    con.row_factory = sqlite3.Row
    try:
        return con.execute(ROWS).fetchall()
    finally:
        con.close()


def collect(
    db: str, out: Path, limit: int | None, early: bool = False, validated: bool = False
) -> None:
    """Re-solve the recorded solves of ``db`` and write their histories to ``out``
    (``early``: with the early stop on, to measure it, not to judge it; ``validated``:
    only the recorded validated ones, the solves a rule must never stop)."""
    from locoman.workers.trajopt import solve_sequence, stall

    # the histories must run as far as the other rules let them: the early stop is
    # judged on them (``rule``), so it is off here (early_fires reads this at each call)
    if not early:
        stall.EARLY_START = 10**9
    rows = [r for r in _records(db) if r["validated"] or not validated][:limit]
    scenarios: dict[str, object] = {}
    solves = []
    for i, row in enumerate(rows):
        sc = scenarios.setdefault(row["scenario_text"], parse_scenario(row["scenario_text"]))
        prefix = Prefix.parse(row["prefix"], sc)
        configs = decode_configurations(row["configurations"])
        t0 = time.perf_counter()
        r = solve_sequence(sc, prefix, list(configs))
        wall = time.perf_counter() - t0
        rec = {
            "solution_id": row["id"],
            "prefix": row["prefix"],
            "depth": prefix.depth,
            "guess": row["guess_id"] is not None,
            "recorded": {
                "validated": bool(row["validated"]),
                "status": row["status"],
                "solver": row["solver"],
                "iterations": row["iterations"],
                "solve_time_s": row["solve_time_s"],
            },
            "validated": r.validated,
            "status": r.status,
            "solver": r.solver,
            "iterations": r.iterations,
            "solve_time_s": r.solve_time_s,
            "wall_s": wall,
            "timings": {k: v for k, v in r.timings.items() if k not in HISTORY_KEYS},
            "histories": r.histories(),
        }
        solves.append(rec)
        print(
            f"[{i + 1}/{len(rows)}] solution {row['id']}: recorded "
            f"{'validated' if row['validated'] else 'failed'} {row['status']} "
            f"{row['iterations']} it; now {'validated' if r.validated else 'failed'} "
            f"{r.status} {r.iterations} it {r.solve_time_s:.1f} s",
            flush=True,
        )
        out.write_text(
            json.dumps(
                {
                    "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
                    "db": db,
                    "scenario": row["scenario"],
                    "command": " ".join(sys.argv),
                    "recorded_solves": len(_records(db)),
                    "early_stop": early,
                    "solves": solves,
                },
                indent=1,
            )
        )


def _phase1_runs(solve: dict) -> list[tuple[str, list[float], float]]:
    """(key, phase-1 history, solver time per iterate [s]) of each attempt of a solve:
    phase 1 of the result's solver and, after a fallback, the first attempt's."""
    t, h = solve["timings"], solve["histories"]
    out = []
    if "phase1_violation" in h:
        s = t.get("phase1_s", solve["solve_time_s"] - t.get("fallback_s", 0.0))
        out.append(("phase1_violation", h["phase1_violation"], s / len(h["phase1_violation"])))
    if "fallback_phase1_violation" in h:
        n = len(h["fallback_phase1_violation"])
        out.append(
            ("fallback_phase1_violation", h["fallback_phase1_violation"], t["fallback_s"] / n)
        )
    return out


def _worst_ratio(h: list[float], rule: dict) -> float:
    """The largest best(last window) / best(before) of a history at the iterates where
    the rule looks (n ≥ start, best so far above its violation): it fires at a factor
    below this."""
    import numpy as np

    a, w = np.asarray(h, dtype=float), rule["window"]
    if len(a) <= max(rule["start"], w):
        return 0.0
    best = np.minimum.accumulate(a)
    recent = np.lib.stride_tricks.sliding_window_view(a, w).min(axis=1)
    n = np.arange(max(rule["start"], w), len(a))
    n = n[best[n] > rule["violation"]]
    return float((recent[n - w + 1] / best[n - w]).max()) if len(n) else 0.0


def judge(solves: list[dict], rule: dict) -> dict:
    """False stops, stops and times of one rule (``stall.early_fires``' constants)."""
    from locoman.workers.trajopt import stall

    false_stops, worst, rows, before, after = [], 0.0, [], [], []
    for s in solves:
        runs = _phase1_runs(s)
        if s["validated"]:
            for key, h, _ in runs:
                if stall.early_stop_at(h, **rule) is not None:
                    false_stops.append([s["solution_id"], s["source"], key])
                worst = max(worst, _worst_ratio(h, rule))
            continue
        stop = None
        # the first attempt runs first: a stop there is the verdict
        for key, h, per in sorted(runs, key=lambda r: r[0] != "fallback_phase1_violation"):
            k = stall.early_stop_at(h, **rule)
            if key == "fallback_phase1_violation" and k == len(h) - 1:
                k = None  # the slow opening that ended this attempt comes first (StallStop)
            if k is not None:
                spent = s["timings"].get("fallback_s", 0.0) if key == "phase1_violation" else 0.0
                stop = {"attempt": key, "iteration": k, "est_s": round(spent + (k + 1) * per, 2)}
                break
        rows.append(
            {
                "solution_id": s["solution_id"],
                "source": s["source"],
                "status": s["status"],
                "iterations": s["iterations"],
                "solve_time_s": round(s["solve_time_s"], 2),
                "stop": stop,
            }
        )
        before.append(s["solve_time_s"])
        after.append(stop["est_s"] if stop else s["solve_time_s"])
    return {
        "rule": rule,
        "false_stops": false_stops,
        "validated_worst_ratio": worst,
        "failed_stopped": sum(r["stop"] is not None for r in rows),
        "stop_iterations": sorted(r["stop"]["iteration"] for r in rows if r["stop"]),
        "median_failed_s_before": statistics.median(before) if before else None,
        "median_failed_s_after": statistics.median(after) if after else None,
        "failed_rows": rows,
    }


#: the constants a sweep tries (``--sweep``), around the chosen ones
SWEEP = {
    "start": (20, 40, 60),
    "window": (5, 10, 15, 20, 25, 30),
    "factor": (0.5, 0.9, 0.95, 0.99, 0.999),
    "violation": (0.1, 0.3),
}


def evaluate(files: list[str], out: Path, sweep: bool) -> dict:
    """The chosen rule's (and with ``sweep`` every ``SWEEP`` rule's) figures."""
    import itertools

    from locoman.workers.trajopt import stall

    solves, recorded = [], {}
    for f in files:
        d = json.loads(Path(f).read_text())
        solves += [dict(s, source=d["db"]) for s in d["solves"]]
        recorded[d["db"]] = {"date": d["date"], "recorded_solves": d["recorded_solves"]}
    chosen = dict(
        start=stall.EARLY_START,
        window=stall.EARLY_WINDOW,
        factor=stall.EARLY_FACTOR,
        violation=stall.EARLY_VIOLATION,
    )
    agree = sum(s["validated"] == s["recorded"]["validated"] for s in solves)
    summary = {
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "command": " ".join(sys.argv),
        "histories": recorded,
        "solves": len(solves),
        "validated": sum(s["validated"] for s in solves),
        "failed": sum(not s["validated"] for s in solves),
        "reproduce_recorded_outcome": agree,
        "guess_warm_started_in_record": sum(s["guess"] for s in solves),
        "validated_phase1_last_above_violation": max(
            (
                max(
                    (i for i, _ in enumerate(h) if min(h[: i + 1]) > chosen["violation"]),
                    default=-1,
                )
                for s in solves
                if s["validated"]
                for _, h, _ in _phase1_runs(s)
            ),
            default=None,
        ),
        "chosen": judge(solves, chosen),
    }
    if sweep:
        grid = []
        for values in itertools.product(*SWEEP.values()):
            r = judge(solves, dict(zip(SWEEP, values, strict=True)))
            r.pop("failed_rows")
            grid.append(r)
        summary["sweep"] = grid
    out.write_text(json.dumps(summary, indent=1))
    return summary


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("collect", help="re-solve a database's TO solves, record histories")
    c.add_argument("db")
    c.add_argument("out", type=Path)
    c.add_argument("--limit", type=int, default=None)
    c.add_argument("--early", action="store_true", help="keep the early stop on (measure it)")
    c.add_argument("--validated", action="store_true", help="only the validated solves")
    r = sub.add_parser("rule", help="evaluate stall.early_stop_at on collected histories")
    r.add_argument("files", nargs="+")
    r.add_argument("--out", type=Path, default=Path("bench/results/early_stop_rule.json"))
    r.add_argument("--sweep", action="store_true", help="also judge every SWEEP rule")
    a = ap.parse_args()
    if a.cmd == "collect":
        if not Path(a.db).is_file():
            sys.exit(f"no database at {a.db}")
        collect(a.db, a.out, a.limit, a.early, a.validated)
    else:
        s = evaluate(a.files, a.out, a.sweep)
        chosen = {k: v for k, v in s["chosen"].items() if k != "failed_rows"}
        print(
            json.dumps(
                {**{k: v for k, v in s.items() if k not in ("chosen", "sweep")}, "chosen": chosen},
                indent=1,
            )
        )


if __name__ == "__main__":
    main()
