"""Integrated momentum drift of every validated solution of a run (or of files).

For each plan: the validator's integrated balances of robot and box (largest over the
intervals, as a fraction of the 1 % bound of ``common.end_state.drift_bounds``), their
median over the intervals, and the knot-wise readings (``momentum_rate``,
``object_newton_euler`` [N]). Prints the largest and the median over the plans and how
many exceed the bound; writes ``bench/results/drift.json`` (or ``--out``) with the date,
the commit and the command. A run recorded before the integrated balance became exact
reads here with the same (current) validator.

Run: ``.venv/bin/python bench/bench_drift.py --db runs/s1.db --run 1 [--out FILE]``
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from datetime import UTC, datetime
from pathlib import Path

from bench_simulate import _commit, _plans
from figures import DRIFTS, physical_figures

OUT = Path(__file__).resolve().parent / "results" / "drift.json"
#: the keys of ``figures.physical_figures`` this bench reports
KEYS = (
    *(f"drift_{n}_{w}_of_bound" for n in DRIFTS.values() for w in ("max", "median")),
    "knot_rate_gap_N",
    "knot_box_gap_N",
)


def plan_drift(traj) -> dict:
    """Drift figures of one trajectory (fractions of the bound; knot-wise readings [N])."""
    figures = physical_figures(traj)
    return {k: figures[k] for k in KEYS}


def measure(args) -> dict:
    rows = [{"key": key, "family": fam, **plan_drift(traj)} for key, fam, traj in _plans(args)]
    summary = {}
    for name in [*DRIFTS.values()]:
        col = [r[f"drift_{name}_max_of_bound"] for r in rows]
        summary[name] = {
            "largest_of_bound": max(col, default=None),
            "median_of_bound": statistics.median(col) if col else None,
            "over_bound": sum(v > 1.0 for v in col),
        }
    for key in ("knot_rate_gap_N", "knot_box_gap_N"):
        col = [r[key] for r in rows]
        summary[key] = {
            "largest": max(col, default=None),
            "median": statistics.median(col) if col else None,
        }
    return {
        "measured": datetime.now(UTC).isoformat(timespec="seconds"),
        "commit": _commit(),
        "command": " ".join(["bench/bench_drift.py", *sys.argv[1:]]),
        "plans": len(rows),
        "summary": summary,
        "rows": rows,
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--db", type=Path, default=None, help="a run's SQLite file")
    p.add_argument("--run", type=int, default=1, help="run id in --db (default 1)")
    p.add_argument("--file", action="append", default=[], help="a trajectory .npz (repeatable)")
    p.add_argument("--limit", type=int, default=None, help="at most N solutions, best first")
    p.add_argument("--out", type=Path, default=OUT)
    args = p.parse_args(argv)
    res = measure(args)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(res, indent=2))
    print(f"{res['plans']} plans")
    for name, v in res["summary"].items():
        print(f"  {name:16s} " + "  ".join(f"{k} {x:.4g}" for k, x in v.items() if x is not None))
    return 0


if __name__ == "__main__":
    sys.exit(main())
