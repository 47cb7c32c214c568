"""The scene zoo: every shipped scene searched with its default rules and a stated budget.

For every scene (default: the zoo, i.e. every shipped scene but the paper's two) the
door checks run first (``common.door``: a refused scene is counted and not searched);
then one search runs through ``locoman run``'s machinery (embedded coordinator, W
spawned workers, real Zenoh on loopback, ``--no-cache``, a fresh SQLite file
``DIR/<scene>[-<order>].db``) until it finishes or its time budget ends: ``--budget``
seconds for a scene the door says a lift can reach, ``--throw-budget`` for one it says
is out of reach (the box must fly, and the search needs more kinematic expansions).

Per scene: the door's verdict, validated solutions, their behaviour families, time to
the first validated solution, expansions done and total wall time; medians over the
searched scenes. ``--order`` runs every scene with another successor order (the rest
of the preset stays) to compare orders across the zoo. JSON:
``bench/results/zoo[-<order>].json``.

    .venv/bin/python bench/bench_zoo.py [--scene NAME ...] [--budget 90]
        [--throw-budget 300] [--order stance|statics|...] [--workers W] [--db zoo/]
        [--seed 0] [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from datetime import UTC, datetime
from pathlib import Path

from bench_search import metrics

from locoman.common import door
from locoman.common.scenario import ORDERS
from locoman.common.scenario_files import load_scenario, scenario_names
from locoman.coordinator.queue.runner import run_embedded
from locoman.coordinator.reports import family_counts
from locoman.coordinator.store.db import open_reader

RESULTS = Path(__file__).parent / "results"
PAPER_SCENES = ("scenario1", "scenario2")


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", action="append", help="repeatable; default: the zoo")
    ap.add_argument("--budget", type=float, default=90.0, help="[s] per reachable scene")
    ap.add_argument("--throw-budget", type=float, default=300.0, help="[s] per throw scene")
    ap.add_argument("--order", choices=ORDERS, default=None, help="default: the preset's")
    ap.add_argument("--workers", type=int, default=None, help="default: CPU count")
    ap.add_argument("--db", type=Path, default=Path("zoo"), help="folder of the run files")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    args.scene = args.scene or [n for n in scenario_names() if n not in PAPER_SCENES]
    if args.out is None:
        args.out = RESULTS / (f"zoo-{args.order}.json" if args.order else "zoo.json")
    return args


def one_scene(name: str, args: argparse.Namespace) -> dict:
    scenario = load_scenario(name)
    report = door.inspect(scenario)
    throw = any(f.check == "reach" for f in report.warnings)
    row = {
        "scene": name,
        "description": scenario.description,
        "door": "refused" if report.errors else "passed",
        "door_findings": report.lines(),
        "kind": "throw" if throw else "lift",
    }
    if report.errors:
        print(f"{name}: refused at the door: {report.errors[0].message}", file=sys.stderr)
        return row
    budget = args.throw_budget if throw else args.budget
    db = args.db / (f"{name}-{args.order}.db" if args.order else f"{name}.db")
    db.unlink(missing_ok=True)
    print(f"{name}: {row['kind']}, budget {budget:g} s -> {db}", file=sys.stderr, flush=True)
    summary = run_embedded(
        name,
        seed=args.seed,
        workers=args.workers,
        db=db,
        use_cache=False,
        search={"order": args.order},
        time_limit_s=budget,
    )
    m = metrics(db, summary["run_id"])
    engine = open_reader(db)
    with engine.connect() as conn:
        families = family_counts(conn, summary["run_id"])
    engine.dispose()
    row.update(
        budget_s=budget,
        rules=scenario.search.rules,
        order=args.order or scenario.search.order,
        expansions=summary["iterations"],
        validated=m["validated"],
        to_solves=m["to_solves"],
        families=families,
        first_solution_s=m["first_solution_s"],
        total_s=summary["elapsed_s"],
        finished=summary["stopped"] is None,
    )
    print(
        f"{name}: {row['validated']} validated, {len(families)} families, first "
        f"{_s(row['first_solution_s'])}, {row['expansions']} expansions in {row['total_s']:.0f} s",
        file=sys.stderr,
        flush=True,
    )
    return row


def _s(value: float | None) -> str:
    return "—" if value is None else f"{value:.1f} s"


def table(rows: list[dict]) -> str:
    head = (
        f"{'scene':<16} {'kind':<5} {'door':<7} {'valid.':>6} {'first':>8} {'total':>7}  families"
    )
    lines = [head, "-" * len(head)]
    for r in rows:
        if r["door"] == "refused":
            lines.append(f"{r['scene']:<16} {r['kind']:<5} refused  {r['door_findings'][0]}")
            continue
        fams = ", ".join(f"{k} ×{v}" for k, v in r["families"].items()) or "—"
        lines.append(
            f"{r['scene']:<16} {r['kind']:<5} {r['door']:<7} {r['validated']:>6} "
            f"{_s(r['first_solution_s']):>8} {r['total_s']:>6.0f}s  {fams}"
        )
    return "\n".join(lines)


def summary(rows: list[dict]) -> dict:
    searched = [r for r in rows if r["door"] == "passed"]
    firsts = [r["first_solution_s"] for r in searched if r["first_solution_s"] is not None]
    return {
        "scenes": len(rows),
        "refused_at_door": sum(r["door"] == "refused" for r in rows),
        "with_validated": sum(r["validated"] > 0 for r in searched),
        "validated_median": statistics.median([r["validated"] for r in searched])
        if searched
        else None,
        "validated_total": sum(r["validated"] for r in searched),
        "first_solution_median_s": statistics.median(firsts) if firsts else None,
    }


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    args.db.mkdir(parents=True, exist_ok=True)
    rows = [one_scene(name, args) for name in args.scene]
    commit = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=False
    ).stdout.strip()
    result = {
        "measured": datetime.now(UTC).isoformat(timespec="seconds"),
        "commit": commit,
        "command": "python bench/bench_zoo.py " + " ".join(sys.argv[1:]),
        "args": {k: str(v) if isinstance(v, Path) else v for k, v in vars(args).items()},
        "scenes": rows,
        "summary": summary(rows),
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1) + "\n")
    print(table(rows))
    print(json.dumps(result["summary"]))
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
