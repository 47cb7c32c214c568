"""Benchmark of problem (8): the old and the new solver side by side on the same prefixes.

Samples prefixes of depth 1..3 reachable from scenario 1's c_init (every depth-1
successor, then children of feasible prefixes drawn with a seeded generator; the tree
is grown with the old solver's verdicts and configurations). Every prefix is solved,
interleaved in one run, by
  - ``old_cold``: ``nlp_solver = "ipopt"`` without a warm start (the README's former number),
  - ``old``:      ``nlp_solver = "ipopt"`` warm-started from the parent's configurations
                  (what the search did before),
  - ``new``:      ``nlp_solver = "incremental"`` from the same parent configurations
                  (q_D only, falling back to the joint IPOPT solve).
Times are wall times of ``solve_prefix`` (build + IPOPT + re-check + retries/fallback)
[s]; IPOPT's own time and iteration counts give the per-iteration cost. Prints medians
per depth, the ratio old/new, verdict agreement and J_kin differences; writes
``bench/results/kinematic.json``.

    .venv/bin/python bench/bench_kinematic.py [--prefixes 200] [--seed 0] [--scenario scenario1]

The depth-1 NLP (the joint depth-1 solve and every incremental solve) runs compiled
under the default ``LOCOMAN_KIN_COMPILE=1`` (``workers/kinematic/compiled.py``; on a
cold cache the warm-up waits for gcc), interpreted with ``LOCOMAN_KIN_COMPILE=0``; the
summary records it and the CPU model.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import time
from pathlib import Path

import numpy as np
from kin_timing import timed_solve

from locoman.common.modes import Prefix, initial_mode, successors
from locoman.common.scenario_files import load_scenario
from locoman.workers.kinematic import initial_configuration
from locoman.workers.kinematic.problem import get_nlp

SOLVERS = ("old_cold", "old", "new")


def stats(xs) -> dict:
    xs = np.asarray(xs, dtype=float)
    if xs.size == 0:
        return {"n": 0}
    return {
        "n": int(xs.size),
        "median": float(np.median(xs)),
        "p90": float(np.percentile(xs, 90)),
        "mean": float(xs.mean()),
    }


def _load() -> float:
    return os.getloadavg()[0]


def _cpu_model() -> str:
    """The CPU's model name (Linux), to tell runs on different machines apart."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--prefixes", type=int, default=200, help="at least this many prefixes")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--scenario", default="scenario1")
    args = ap.parse_args()
    base = load_scenario(args.scenario)
    kin = base.kinematic
    scen = {
        "old_cold": dataclasses.replace(
            base, kinematic=dataclasses.replace(kin, nlp_solver="ipopt")
        ),
        "old": dataclasses.replace(base, kinematic=dataclasses.replace(kin, nlp_solver="ipopt")),
        "new": dataclasses.replace(
            base, kinematic=dataclasses.replace(kin, nlp_solver="incremental")
        ),
    }
    rng = np.random.default_rng(args.seed)
    build_s = {}
    for d in (1, 2, 3):
        t0 = time.perf_counter()
        get_nlp(base, d, wait=True)  # a cold cache: compile before timing
        build_s[d] = time.perf_counter() - t0
    t0 = time.perf_counter()
    get_nlp(base, 1, incremental=True, wait=True)
    build_s["incremental"] = time.perf_counter() - t0

    rows: list[dict] = []
    frontier: dict[int, list] = {1: [], 2: [], 3: []}
    root = Prefix((initial_mode(base),))
    loads = [_load()]

    def run(prefix: Prefix, parent_cfg) -> None:
        row = {"depth": prefix.depth, "prefix": prefix.format()}
        order = SOLVERS if len(rows) % 2 == 0 else SOLVERS[::-1]  # interleave: same load
        results = {}
        for name in order:
            warm = None if name == "old_cold" else parent_cfg
            results[name], row[name] = timed_solve(scen[name], prefix, warm)
        rows.append(row)
        if results["old"].feasible:
            frontier[prefix.depth].append((prefix, results["old"].configurations))
        print(f"\r{len(rows)} prefixes", end="", flush=True)

    init_cfg = [initial_configuration(base)]
    for child in successors(root.last, base):
        run(root.extend(child), init_cfg)
    n1 = len(rows)
    quota = {2: n1 + max(int(args.prefixes * 0.4) - n1, args.prefixes // 5)}
    quota[3] = quota[2] + max(args.prefixes - quota[2], args.prefixes // 2)
    for depth in (2, 3):
        parents = frontier[depth - 1]
        while len(rows) < quota[depth] and parents:
            prefix, cfg = parents[rng.integers(len(parents))]
            options = successors(prefix.last, base)
            run(prefix.extend(options[rng.integers(len(options))]), cfg)
            loads.append(_load())
    print()
    summary = summarise(rows, args, build_s, loads)
    report(summary)
    out = Path(__file__).parent / "results" / "kinematic.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps({"summary": summary, "rows": rows}, indent=1))
    print(f"wrote {out}")


def summarise(rows, args, build_s, loads) -> dict:
    summary = {
        "scenario": args.scenario,
        "prefixes": len(rows),
        "seed": args.seed,
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "build_s": build_s,
        "machine": {
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
            "load_1min_median": float(np.median(loads)),
            "load_1min_max": float(np.max(loads)),
            "cpu": _cpu_model(),
            "kin_compile": os.environ.get("LOCOMAN_KIN_COMPILE", "1"),
        },
        "by_depth": {},
    }
    for d in (1, 2, 3):
        at = [r for r in rows if r["depth"] == d]
        if not at:
            continue
        block = {}
        for name in SOLVERS:
            its = sum(r[name]["iterations"] for r in at)
            block[name] = {
                "wall": stats([r[name]["wall_s"] for r in at]),
                "wall_feasible": stats([r[name]["wall_s"] for r in at if r[name]["feasible"]]),
                "wall_infeasible": stats(
                    [r[name]["wall_s"] for r in at if not r[name]["feasible"]]
                ),
                "iterations_median": float(np.median([r[name]["iterations"] for r in at])),
                "per_iteration_ms": 1e3 * sum(r[name]["ipopt_s"] for r in at) / max(its, 1),
                "feasible": sum(r[name]["feasible"] for r in at),
            }
        new_by = [r["new"]["solver"] for r in at]
        block["new_solver_counts"] = {s: new_by.count(s) for s in sorted(set(new_by))}
        block["ratio_old_over_new"] = (
            block["old"]["wall"]["median"] / block["new"]["wall"]["median"]
        )
        block["ratio_old_cold_over_new"] = (
            block["old_cold"]["wall"]["median"] / block["new"]["wall"]["median"]
        )
        summary["by_depth"][d] = block
    both = [r for r in rows if r["new"]["feasible"] and r["old"]["feasible"]]
    dj = np.array([abs(r["new"]["j_kin"] - r["old"]["j_kin"]) for r in both])
    summary["agreement"] = {
        "new_vs_old": float(np.mean([r["new"]["feasible"] == r["old"]["feasible"] for r in rows])),
        "new_vs_old_cold": float(
            np.mean([r["new"]["feasible"] == r["old_cold"]["feasible"] for r in rows])
        ),
        "old_vs_old_cold": float(
            np.mean([r["old"]["feasible"] == r["old_cold"]["feasible"] for r in rows])
        ),
        "new_only_feasible": sum(r["new"]["feasible"] and not r["old"]["feasible"] for r in rows),
        "old_only_feasible": sum(r["old"]["feasible"] and not r["new"]["feasible"] for r in rows),
        "j_kin_abs_diff": {
            "median": float(np.median(dj)) if dj.size else None,
            "p90": float(np.percentile(dj, 90)) if dj.size else None,
            "max": float(dj.max()) if dj.size else None,
        },
    }
    return summary


def report(summary: dict) -> None:
    print(
        f"{'depth':>5} {'solver':>8} {'n':>4} {'median s':>9} {'p90 s':>7} "
        f"{'feas med':>8} {'infeas med':>10} {'it med':>6} {'ms/it':>6} {'feasible':>8}"
    )
    for d, block in summary["by_depth"].items():
        for name in SOLVERS:
            b = block[name]
            w, f, i = b["wall"], b["wall_feasible"], b["wall_infeasible"]
            print(
                f"{d:>5} {name:>8} {w['n']:>4} {w['median']:>9.3f} {w['p90']:>7.3f} "
                f"{f.get('median', float('nan')):>8.3f} {i.get('median', float('nan')):>10.3f} "
                f"{b['iterations_median']:>6.0f} {b['per_iteration_ms']:>6.2f} {b['feasible']:>8}"
            )
        print(
            f"depth {d}: median old/new {block['ratio_old_over_new']:.2f}x, "
            f"old_cold/new {block['ratio_old_cold_over_new']:.2f}x, "
            f"new produced by {block['new_solver_counts']}"
        )
    a = summary["agreement"]
    dj = a["j_kin_abs_diff"]
    print(
        f"verdicts: new = old on {a['new_vs_old']:.1%}, "
        f"new = old_cold on {a['new_vs_old_cold']:.1%} (old = old_cold on "
        f"{a['old_vs_old_cold']:.1%}); new-only feasible {a['new_only_feasible']}, "
        f"old-only feasible {a['old_only_feasible']}; "
        f"|J_kin new - old| median {dj['median']}, max {dj['max']}"
    )
    m = summary["machine"]
    print(
        f"load average (1 min) median {m['load_1min_median']:.2f}, max {m['load_1min_max']:.2f};"
        f" CPU {m['cpu']}; LOCOMAN_KIN_COMPILE={m['kin_compile']}"
    )


if __name__ == "__main__":
    main()
