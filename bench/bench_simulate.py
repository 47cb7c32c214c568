"""Benchmark of the MuJoCo rollouts: every validated solution of a run, simulated.

For each validated solution of ``--run`` in ``--db`` (or each ``--file``): one rollout
(``workers.simulate.simulate``, default settle 1 s, ``--controller``), its verdict and
wall time. Prints, per behaviour family (``common.families``), how many execute, the
first failing criterion of each failure and how often each criterion failed, then the
median wall time per rollout and per simulated second. Writes
``bench/results/simulate.json`` (or ``--out``) with the date, the commit and the
command. The model build is timed apart (once per scenario, cached after).

Run: ``.venv/bin/python bench/bench_simulate.py --db runs/s1.db --run 1``
     ``.venv/bin/python bench/bench_simulate.py --file lift.npz --file throw.npz``
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from collections import Counter, defaultdict
from datetime import UTC, datetime
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from locoman.common.trajectory import Trajectory  # noqa: E402

OUT = Path(__file__).resolve().parent / "results" / "simulate.json"


def _commit() -> str:
    root = Path(__file__).resolve().parents[1]
    try:
        out = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            check=True,
        )
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return out.stdout.strip()


def _plans(args) -> list[tuple[str, str, Trajectory]]:
    """(key, family, trajectory) of every plan to roll out."""
    plans = [(Path(f).stem, "file", Trajectory.load(f)) for f in args.file]
    if args.db is not None:
        from locoman.coordinator import reports
        from locoman.coordinator.store.db import open_reader

        engine = open_reader(args.db)
        try:
            with engine.connect() as conn:
                rows = [s for s in reports.list_solutions(conn, args.run) if s["validated"]]
                for s in rows[: args.limit]:
                    traj = reports.solution_trajectory(conn, s["id"])
                    plans.append((str(s["id"]), s.get("family") or "unlabelled", traj))
        finally:
            engine.dispose()
    return plans


def measure(args) -> dict:
    from locoman.workers.simulate import simulate
    from locoman.workers.simulate.rollout import scene_model

    plans = _plans(args)
    builds = {}
    for _, _, traj in plans:
        if traj.scenario not in builds:
            t0 = time.perf_counter()
            scene_model(traj.scenario)
            builds[traj.scenario] = time.perf_counter() - t0
    rows = []
    for key, family, traj in plans:
        sim = simulate(traj, settle=args.settle, controller=args.controller)
        v = sim.verdict
        span = float(traj.t[-1] - traj.t[0]) + args.settle
        rows.append(
            {
                "solution": key,
                "family": family,
                "executed": v.executed,
                "first_failure": v.first_failure,
                "failed": [c for c, held in v.held.items() if not held],
                "wall_time_s": sim.wall_time_s,
                "simulated_s": span,
                "figures": vars(v.figures),
            }
        )
        shown = "executed" if v.executed else f"failed: {v.first_failure}"
        print(f"{key:>8}  {family:<28} {shown:<28} {sim.wall_time_s:6.2f} s wall / {span:.2f} s")
    families: dict[str, dict] = defaultdict(lambda: {"solutions": 0, "executed": 0})
    failures: dict[str, Counter] = defaultdict(Counter)
    failed: dict[str, Counter] = defaultdict(Counter)
    for r in rows:
        f = families[r["family"]]
        f["solutions"] += 1
        f["executed"] += r["executed"]
        if not r["executed"]:
            failures[r["family"]][r["first_failure"]] += 1
        failed[r["family"]].update(r["failed"])
    for name, f in families.items():
        f["share_executed"] = f["executed"] / f["solutions"]
        f["first_failures"] = dict(failures[name])
        f["failed_criteria"] = dict(failed[name])
    walls = [r["wall_time_s"] for r in rows]
    return {
        "measured": datetime.now(UTC).isoformat(timespec="seconds"),
        "commit": _commit(),
        "command": " ".join(["bench/bench_simulate.py", *sys.argv[1:]]),
        "settle_s": args.settle,
        "controller": args.controller,
        "model_build_s": list(builds.values()),
        "rollouts": len(rows),
        "executed": sum(r["executed"] for r in rows),
        "median_wall_time_s": statistics.median(walls) if walls else None,
        "median_wall_per_simulated_s": (
            statistics.median(r["wall_time_s"] / r["simulated_s"] for r in rows) if rows else None
        ),
        "families": dict(families),
        "rows": rows,
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--db", help="database URL or SQLite file of the run")
    p.add_argument("--run", type=int, default=1, help="run id (default 1)")
    p.add_argument("--file", action="append", default=[], help="a trajectory file (.npz)")
    p.add_argument("--limit", type=int, default=None, help="at most N solutions, best first")
    p.add_argument("--settle", type=float, default=1.0, help="settle time [s]")
    p.add_argument("--controller", default="pd", choices=("pd", "wbc"), help="default pd")
    p.add_argument("--out", type=Path, default=OUT, help="JSON output")
    args = p.parse_args(argv)
    if args.db is None and not args.file:
        p.error("give --db (with --run) or at least one --file")
    res = measure(args)
    print()
    for name, f in sorted(res["families"].items()):
        print(
            f"{name:<28} executed {f['executed']:>3} of {f['solutions']:>3}"
            f"  ({100 * f['share_executed']:.0f} %)  first failures: {f['first_failures']}"
        )
        print(f"{'':<28} criteria failed: {f['failed_criteria']}")
    if res["rollouts"]:
        print(
            f"median wall time per rollout {res['median_wall_time_s']:.2f} s "
            f"({res['median_wall_per_simulated_s']:.2f} s per simulated second), "
            f"model build {', '.join(f'{b:.1f}' for b in res['model_build_s'])} s"
        )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
