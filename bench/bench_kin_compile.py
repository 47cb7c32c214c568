"""What compiling the depth-2 and depth-3 joint NLPs of problem (8) buys on a search's prefixes.

Re-solves recorded kinematic prefixes of a run database the way a worker does
(``solve_prefix`` with the parent's stored configurations as the warm start; the root's
are x_init) under two settings, interleaved in one process so both see the same load:
  - ``depth1``: ``LOCOMAN_KIN_COMPILE=1`` (the depth-1 NLP compiled: the joint depth-1
    solve, every incremental solve and every relaxation; depth 2-3 joint solves
    interpreted),
  - ``all``:    ``LOCOMAN_KIN_COMPILE=all`` (every depth of the search compiled).
The sample: every node whose recorded verdict came from a depth ≥ 2 joint solve
(``nodes.solver = 'ipopt'``, the only solves the setting changes), then a seeded uniform
draw of the other solved nodes (``incremental``, ``relaxed``, depth-1 ``ipopt``) up to
``--sample``; ``rule`` nodes (no solve, 0 s in both) are counted, not solved. Prints
per-depth medians and totals of each setting's wall time of ``solve_prefix`` [s], the
database-wide estimate (each (depth, recorded solver) stratum's mean × its node count),
and every verdict that differs between the settings; writes
``bench/results/kin_compile.json``.

    LOCOMAN_CACHE_DIR=... .venv/bin/python bench/bench_kin_compile.py DB [--sample 150] [--seed 0]

Every entry must exist in the cache first (``LOCOMAN_KIN_COMPILE=all locoman compile
SCENARIO``); the database is opened read-only.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sqlite3
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from kin_timing import timed_solve  # noqa: E402

from locoman.common.modes import Prefix  # noqa: E402
from locoman.common.scenario_files import parse_scenario  # noqa: E402
from locoman.coordinator.store.codec import decode_configurations  # noqa: E402
from locoman.workers.kinematic import initial_configuration  # noqa: E402
from locoman.workers.kinematic import problem as problem_module  # noqa: E402
from locoman.workers.kinematic.compile_entry import kin_spec  # noqa: E402

OUT = Path(__file__).resolve().parent / "results" / "kin_compile.json"
SETTINGS = {"depth1": "1", "all": "all"}


def solver_sets(scenario) -> dict[str, dict]:
    """Each setting's per-process solvers (``problem._NLPS``), loaded once."""
    for d in range(1, scenario.search.depth + 1):
        spec = kin_spec(scenario, d)
        if not spec.done():
            raise SystemExit(
                f"no cache entry {spec.folder}; run LOCOMAN_KIN_COMPILE=all locoman compile first"
            )
    sets = {}
    for name, value in SETTINGS.items():
        os.environ["LOCOMAN_KIN_COMPILE"] = value
        problem_module._NLPS.clear()
        for d in range(1, scenario.search.depth + 1):
            problem_module.get_nlp(scenario, d)
        problem_module.get_nlp(scenario, 1, incremental=True)
        sets[name] = dict(problem_module._NLPS)
        compiled = sorted({s.depth for s in sets[name].values() if s.compiled})
        print(f"{name}: compiled depths {compiled}")
    return sets


def sample_nodes(db, sample: int, seed: int) -> tuple[list[tuple], dict]:
    """The nodes to solve and every stratum's node count in the database."""
    rows = db.execute(
        "select id, parent_id, depth, prefix, solver, status, solve_time_s from nodes "
        "where depth >= 1 and status in ('feasible', 'infeasible') order by id"
    ).fetchall()
    counts: dict[str, int] = {}
    for r in rows:
        key = f"{r[2]}/{r[4]}"
        counts[key] = counts.get(key, 0) + 1
    joint = [r for r in rows if r[2] >= 2 and r[4] == "ipopt"]
    rest = [r for r in rows if r[4] != "rule" and not (r[2] >= 2 and r[4] == "ipopt")]
    rng = np.random.default_rng(seed)
    take = rng.choice(len(rest), size=min(max(sample - len(joint), 0), len(rest)), replace=False)
    chosen = joint + [rest[i] for i in sorted(take)]
    return sorted(chosen), counts


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("db", help="a run database (SQLite file, opened read-only)")
    ap.add_argument("--sample", type=int, default=150, help="nodes to solve")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    db = sqlite3.connect(f"file:{args.db}?mode=ro", uri=True)
    (text,) = db.execute("select scenario_text from runs order by id limit 1").fetchone()
    scenario = parse_scenario(text, source=args.db)
    blobs = dict(db.execute("select id, configurations from nodes"))
    chosen, counts = sample_nodes(db, args.sample, args.seed)
    sets = solver_sets(scenario)
    init = [initial_configuration(scenario)]
    out_rows = []
    loads = [os.getloadavg()[0]]
    for n, (node, parent, depth, text_prefix, solver, status, recorded_s) in enumerate(chosen):
        prefix = Prefix.parse(text_prefix, scenario)
        blob = blobs.get(parent)
        warm = list(decode_configurations(blob)) if blob else init
        row = {"node": node, "depth": depth, "prefix": text_prefix}
        row["recorded"] = {"solver": solver, "status": status, "solve_time_s": recorded_s}
        order = list(SETTINGS) if n % 2 == 0 else list(SETTINGS)[::-1]
        for name in order:
            problem_module._NLPS.clear()
            problem_module._NLPS.update(sets[name])
            _, row[name] = timed_solve(scenario, prefix, warm)
        out_rows.append(row)
        loads.append(os.getloadavg()[0])
        print(f"\r{len(out_rows)}/{len(chosen)} nodes", end="", flush=True)
    print()
    summary = summarise(out_rows, counts, args, scenario, loads)
    report(summary)
    OUT.parent.mkdir(exist_ok=True)
    OUT.write_text(json.dumps({"summary": summary, "rows": out_rows}, indent=1))
    print(f"wrote {OUT}")


def _med(xs) -> float | None:
    return float(np.median(xs)) if len(xs) else None


def summarise(rows, counts, args, scenario, loads) -> dict:
    by_depth = {}
    for d in sorted({r["depth"] for r in rows}):
        at = [r for r in rows if r["depth"] == d]
        block = {"n": len(at)}
        for name in SETTINGS:
            block[name] = {
                "median_s": _med([r[name]["wall_s"] for r in at]),
                "total_s": float(sum(r[name]["wall_s"] for r in at)),
                "feasible": sum(r[name]["feasible"] for r in at),
            }
        joint = [r for r in at if r["depth"] >= 2 and r["all"]["solver"] == "ipopt"]
        block["joint"] = {
            "n": len(joint),
            **{f"{name}_median_s": _med([r[name]["wall_s"] for r in joint]) for name in SETTINGS},
        }
        by_depth[d] = block
    strata: dict[str, dict] = {}
    for r in rows:
        key = f"{r['depth']}/{r['recorded']['solver']}"
        s = strata.setdefault(key, {"n_sampled": 0, "n_db": counts.get(key, 0)})
        s["n_sampled"] += 1
        for name in SETTINGS:
            s[f"{name}_sum_s"] = s.get(f"{name}_sum_s", 0.0) + r[name]["wall_s"]
    estimate = {
        name: float(sum(s["n_db"] * s[f"{name}_sum_s"] / s["n_sampled"] for s in strata.values()))
        for name in SETTINGS
    }
    differ = [
        {"node": r["node"], "prefix": r["prefix"], **{n: r[n]["feasible"] for n in SETTINGS}}
        for r in rows
        if r["depth1"]["feasible"] != r["all"]["feasible"]
    ]
    both = [r for r in rows if r["depth1"]["feasible"] and r["all"]["feasible"]]
    dj = [abs(r["depth1"]["j_kin"] - r["all"]["j_kin"]) for r in both]
    totals = {name: float(sum(r[name]["wall_s"] for r in rows)) for name in SETTINGS}
    return {
        "db": args.db,
        "scenario": scenario.name,
        "seed": args.seed,
        "nodes": len(rows),
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "machine": {
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
            "load_1min_median": float(np.median(loads)),
            "load_1min_max": float(np.max(loads)),
        },
        "by_depth": by_depth,
        "sample_total_s": totals,
        "sample_ratio": totals["depth1"] / max(totals["all"], 1e-12),
        "strata": strata,
        "db_counts": counts,
        "db_estimate_s": estimate,
        "db_estimate_ratio": estimate["depth1"] / max(estimate["all"], 1e-12),
        "verdicts_differ": differ,
        "j_kin_abs_diff_max": float(max(dj)) if dj else None,
    }


def report(summary: dict) -> None:
    print(
        f"{'depth':>5} {'n':>4} {'depth1 med':>10} {'all med':>8} {'depth1 tot':>10} {'all tot':>8}"
    )
    for d, b in summary["by_depth"].items():
        print(
            f"{d:>5} {b['n']:>4} {b['depth1']['median_s']:>10.3f} {b['all']['median_s']:>8.3f} "
            f"{b['depth1']['total_s']:>10.1f} {b['all']['total_s']:>8.1f}   joint {b['joint']}"
        )
    t, e = summary["sample_total_s"], summary["db_estimate_s"]
    print(
        f"sample total: depth1 {t['depth1']:.1f} s, all {t['all']:.1f} s "
        f"({summary['sample_ratio']:.2f}x); database estimate: depth1 {e['depth1']:.1f} s, "
        f"all {e['all']:.1f} s ({summary['db_estimate_ratio']:.2f}x)"
    )
    print(
        f"verdicts differ on {len(summary['verdicts_differ'])}: {summary['verdicts_differ']}; "
        f"max |dJ_kin| {summary['j_kin_abs_diff_max']}"
    )
    m = summary["machine"]
    print(f"load average (1 min) median {m['load_1min_median']:.2f}, max {m['load_1min_max']:.2f}")


if __name__ == "__main__":
    main()
