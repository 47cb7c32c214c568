"""Check the last-configuration relaxation against a search tree's joint-solve verdicts.

For every node of depth ≥ 2 in a run database that went to the joint solve of problem
(8) (``nodes.solver`` = ``ipopt``: feasible or infeasible by the joint solve; a
``relaxed``, ``rule`` or ``incremental`` node never reached it), re-run
``workers.kinematic.solve.check_last`` from the parent's stored configurations and
compare: a node the relaxation refuses but the joint solve found feasible is a
disagreement (the relaxation would have pruned a feasible prefix). Prints the counts,
the joint-solve time the refusals would save and the relaxation's own time (median and
total), and writes ``bench/results/relaxation.json``.

Run: ``.venv/bin/python bench/bench_relaxation.py DB [DB ...] [--limit N]`` (the
scenario is read from the run's own row, so a database of any scenario file works).
"""

from __future__ import annotations

import argparse
import json
import sqlite3
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from locoman.common.modes import Prefix  # noqa: E402
from locoman.common.scenario_files import parse_scenario  # noqa: E402
from locoman.coordinator.store.codec import decode_configurations  # noqa: E402
from locoman.workers.kinematic.solve import check_last  # noqa: E402

OUT = Path(__file__).resolve().parent / "results" / "relaxation.json"


def check(path: str, limit: int | None = None) -> dict:
    """The agreement of the relaxation with the joint solves of one database."""
    db = sqlite3.connect(path)
    (text,) = db.execute("select scenario_text from runs order by id limit 1").fetchone()
    scenario = parse_scenario(text, source=path)
    blobs = dict(db.execute("select id, configurations from nodes"))
    rows = db.execute(
        "select id, parent_id, prefix, status, solve_time_s from nodes "
        "where depth >= 2 and solver = 'ipopt' and status in ('feasible', 'infeasible') "
        "order by id"
    ).fetchall()[:limit]
    out = {"db": path, "scenario": scenario.name, "nodes": 0, "refused": 0}
    out.update(disagree=[], joint_s=0.0, saved_s=0.0)
    spent = []
    for node, parent, text_prefix, status, joint_s in rows:
        prefix = Prefix.parse(text_prefix, scenario)
        configs = blobs.get(parent)
        warm = list(decode_configurations(configs)) if configs else None
        t0 = time.perf_counter()
        result, _ = check_last(scenario, prefix, warm)
        spent.append(time.perf_counter() - t0)
        out["nodes"] += 1
        out["joint_s"] += joint_s or 0.0
        if not result.feasible:
            out["refused"] += 1
            out["saved_s"] += joint_s or 0.0
            if status == "feasible":
                out["disagree"].append(node)
    out["relaxation_s"] = {
        "median": statistics.median(spent) if spent else None,
        "total": sum(spent),
    }
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("db", nargs="+", help="run databases (SQLite files)")
    ap.add_argument("--limit", type=int, default=None, help="first N candidate nodes per DB")
    args = ap.parse_args()
    results = []
    for path in args.db:
        r = check(path, args.limit)
        results.append(r)
        print(
            f"{path} ({r['scenario']}): {r['nodes']} joint-solved nodes, relaxation refuses "
            f"{r['refused']}, disagreements {len(r['disagree'])} {r['disagree']}; their joint "
            f"solves {r['saved_s']:.1f} of {r['joint_s']:.1f} s; relaxation median "
            f"{r['relaxation_s']['median'] or 0:.3f} s, total {r['relaxation_s']['total']:.1f} s"
        )
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps({"date": time.strftime("%Y-%m-%d"), "runs": results}, indent=1))


if __name__ == "__main__":
    main()
