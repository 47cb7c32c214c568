"""Benchmark of problem (8): solve times over prefixes reachable from scenario 1's c_init.

Samples ≥ 200 prefixes of depth 1..3 (every depth-1 successor, then children of
feasible prefixes drawn with a seeded generator), solves each cold and, for depth ≥ 2,
warm-started from its parent's configurations. Prints medians / p90 split by
depth and verdict and writes ``bench/results/kinematic.json``.

    .venv/bin/python bench/bench_kinematic.py [--prefixes 200] [--seed 0] [--scenario scenario1]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np

from common.modes import Prefix, initial_mode, successors
from common.scenario_files import load_scenario
from workers.kinematic import build, solve
from workers.kinematic.problem import get_nlp


def stats(xs):
    xs = np.asarray(xs, dtype=float)
    if xs.size == 0:
        return {"n": 0}
    return {
        "n": int(xs.size),
        "median": float(np.median(xs)),
        "p90": float(np.percentile(xs, 90)),
        "mean": float(xs.mean()),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--prefixes", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--scenario", default="scenario1")
    args = ap.parse_args()
    sc = load_scenario(args.scenario)
    rng = np.random.default_rng(args.seed)
    build_s = {}
    for d in (1, 2, 3):
        t0 = time.perf_counter()
        get_nlp(sc, d)
        build_s[d] = time.perf_counter() - t0

    rows = []
    frontier = {1: [], 2: [], 3: []}
    root = Prefix((initial_mode(sc),))
    init_cfg = None
    quota = {1: None, 2: int(args.prefixes * 0.4), 3: args.prefixes}

    def run(prefix, parent_cfg):
        cold = solve(build(sc, prefix))
        row = {
            "depth": prefix.depth,
            "feasible": cold.feasible,
            "cold_s": cold.solve_time_s,
            "cold_iter": cold.iterations,
            "attempts": cold.attempts,
            "j_kin": cold.j_kin,
        }
        if parent_cfg is not None:
            warm = solve(build(sc, prefix, warm_start=parent_cfg))
            row.update(
                warm_s=warm.solve_time_s, warm_iter=warm.iterations, warm_feasible=warm.feasible
            )
        rows.append(row)
        if cold.feasible:
            frontier[prefix.depth].append((prefix, cold.configurations))
        return row

    for child in successors(root.last, sc):
        run(root.extend(child), init_cfg)
    for depth in (2, 3):
        parents = frontier[depth - 1]
        while len(rows) < quota[depth] and parents:
            prefix, cfg = parents[rng.integers(len(parents))]
            options = successors(prefix.last, sc)
            child = options[rng.integers(len(options))]
            run(prefix.extend(child), cfg)
            print(f"\r{len(rows)} prefixes", end="", flush=True)
    print()

    summary = {
        "scenario": args.scenario,
        "prefixes": len(rows),
        "seed": args.seed,
        "build_s": build_s,
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version()},
        "by_depth": {},
        "warm_vs_cold": {},
    }
    for d in (1, 2, 3):
        at = [r for r in rows if r["depth"] == d]
        summary["by_depth"][d] = {
            "all": stats([r["cold_s"] for r in at]),
            "feasible": stats([r["cold_s"] for r in at if r["feasible"]]),
            "infeasible": stats([r["cold_s"] for r in at if not r["feasible"]]),
            "iterations_median": float(np.median([r["cold_iter"] for r in at])) if at else None,
        }
        warm = [r for r in at if "warm_s" in r]
        if warm:
            summary["warm_vs_cold"][d] = {
                "cold": stats([r["cold_s"] for r in warm]),
                "warm": stats([r["warm_s"] for r in warm]),
                "cold_iter_median": float(np.median([r["cold_iter"] for r in warm])),
                "warm_iter_median": float(np.median([r["warm_iter"] for r in warm])),
                "verdict_agreement": float(
                    np.mean([r["warm_feasible"] == r["feasible"] for r in warm])
                ),
            }
    print(f"{'depth':>5} {'split':>10} {'n':>4} {'median s':>9} {'p90 s':>7}")
    for d, block in summary["by_depth"].items():
        for split in ("all", "feasible", "infeasible"):
            s = block[split]
            if s["n"]:
                print(f"{d:>5} {split:>10} {s['n']:>4} {s['median']:>9.3f} {s['p90']:>7.3f}")
    for d, w in summary["warm_vs_cold"].items():
        print(
            f"depth {d}: cold median {w['cold']['median']:.3f} s ({w['cold_iter_median']:.0f} it), "
            f"warm median {w['warm']['median']:.3f} s ({w['warm_iter_median']:.0f} it), "
            f"verdicts agree {w['verdict_agreement']:.0%}"
        )
    out = Path(__file__).parent / "results" / "kinematic.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps({"summary": summary, "rows": rows}, indent=1))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
