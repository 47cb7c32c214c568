"""Check the statics rule against a search tree's trajectory-optimisation verdicts.

For every prefix of a run database that went to problem (10) (a ``solutions`` row),
ask ``common.statics.unheld_modes`` whether it would have refused the prefix, and
compare with the TO's verdict: a prefix the rule refuses but the validator accepted is
a disagreement (the rule would have pruned a validated behaviour). Prints the counts
and the TO time the refusals would have saved (median per solve and total), and
writes ``bench/results/statics.json``. Meaningful on databases made with
``statics_check = false`` (with it on, no such prefix reaches the TO).

Run: ``.venv/bin/python bench/bench_statics.py DB [DB ...]`` (the scenario is read from
the run's own row).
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
from locoman.common.statics import unheld_modes  # noqa: E402

OUT = Path(__file__).resolve().parent / "results" / "statics.json"


def check(path: str) -> dict:
    """The agreement of the statics rule with the TO verdicts of one database."""
    db = sqlite3.connect(path)
    (text,) = db.execute("select scenario_text from runs order by id limit 1").fetchone()
    scenario = parse_scenario(text, source=path)
    rows = db.execute(
        "select s.id, s.validated, s.solve_time_s, n.prefix from solutions s "
        "join nodes n on n.id = s.node_id order by s.id"
    ).fetchall()
    out = {"db": path, "scenario": scenario.name, "solved": len(rows), "refused": 0}
    out.update(refused_validated=[], kept_validated=0, kept_failed=0)
    saved = []
    for sid, validated, solve_s, text_prefix in rows:
        refused = unheld_modes(scenario, Prefix.parse(text_prefix, scenario))
        if refused:
            out["refused"] += 1
            saved.append(solve_s or 0.0)
            if validated:
                out["refused_validated"].append(sid)
        elif validated:
            out["kept_validated"] += 1
        else:
            out["kept_failed"] += 1
    out["saved_s"] = {"median": statistics.median(saved) if saved else None, "total": sum(saved)}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("db", nargs="+", help="run databases (SQLite files)")
    args = ap.parse_args()
    results = []
    for path in args.db:
        r = check(path)
        results.append(r)
        print(
            f"{path} ({r['scenario']}): {r['solved']} TO-solved prefixes, the rule refuses "
            f"{r['refused']} ({len(r['refused_validated'])} of them validated: "
            f"{r['refused_validated']}); kept {r['kept_validated']} validated, "
            f"{r['kept_failed']} failed; refused solves median "
            f"{r['saved_s']['median'] or 0:.1f} s, total {r['saved_s']['total']:.1f} s"
        )
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps({"date": time.strftime("%Y-%m-%d"), "runs": results}, indent=1))


if __name__ == "__main__":
    main()
