"""Table II as a command: seeded searches per scenario, mean ± std next to the paper's values.

For every scenario and seed 0..N-1 one search runs through ``locoman run``'s machinery
(``coordinator.queue.runner.run_embedded``: embedded coordinator, W spawned workers, real
Zenoh on loopback, no result cache, so every job is a full solve) into its own SQLite
file ``DIR/<scenario>-<expansion>[-<order>]-seed<seed>.db``; a file that already holds a finished
run of the same seed and budget is reused, not run again. With ``--audit N`` (default
50) the pruned goal-reaching prefixes of each run are audited (``coordinator.owners.audit``:
problem (10) solved for up to N of them) for the false-negative row.

The nine rows are Table II's; units are seconds of this machine:

* Converged TO solutions: solutions the solver converged on AND the independent
  validator accepted (``solutions.validated``); the footnote also gives every TO solve
  and the IPOPT-converged ones.
* Time to first solution [s]: first validated solution's ``created_at`` − run start.
* Time per solution [s]: total time / validated solutions (per run, then averaged).
* Pruning False Negative Rate: audited pruned goal prefixes whose TO converges and
  validates / audited ones (Wilson 95 % interval in the footnote).
* Total time [s]: ``runs.finished_at − started_at`` (the coordinator's view).
* Total / Avg. Kinematic solve time [s]: sum / mean of the kin jobs' solver time (eq. 8).
* Total / Avg. TO solve time [s]: sum / mean of the TO jobs' solver time (eq. 10).
  An audit's TO jobs carry the run's id too; ``METRICS_SQL`` leaves them out.

The budget unit is one completed expansion (``runs.iterations_done``). The paper counts
MCTS iterations: a selection that reaches a terminal node and backs its value up. In
locoman a terminal node is exhausted and never selected again, so every iteration is
one expansion and ``iterations_paper`` is ``iterations_done``.

With ``--simulate`` every run also rolls each validated solution out in MuJoCo (``locoman
run --simulate``: a sim job per solution, ``workers.simulate``) into its own file
``DIR/<scenario>-<expansion>[-<order>]-sim-seed<seed>.db``; each run then has
``simulated`` and ``executed`` (the rollouts whose every criterion held), and the table a
row "Executed in MuJoCo". The run's total time then includes the rollouts (it ends with
the last one); the solve-time rows do not.

Mean ± std (``statistics.stdev``, none for one value) over the seeds whose value exists,
with that count n; a missing value prints "—". JSON: ``bench/results/table2.json``
(``table2_instant.json`` with ``--solver instant``, or ``--out FILE``).

    .venv/bin/python bench/bench_table2.py [--scenario scenario1 ...] [--seeds 2]
        [--db table2/] [--workers W] [--rules paper|discovery]
        [--expansion [SCENARIO=]full|widening ...]
        [--order [SCENARIO=]random|object|statics|stance ...]
        [--goal-only-at-limit [SCENARIO=]true|false ...] [--iterations N]
        [--audit 50] [--solver real|instant] [--simulate] [--out FILE] [--json]
        [--reuse-only]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from datetime import UTC, datetime
from pathlib import Path

from bench_search import metrics
from sqlalchemy import text
from table2_rows import EXTRA, PAPER, ROWS, aggregate, table  # noqa: F401 - the rows it measures

from locoman.common.errors import LocomanError
from locoman.common.scenario import ORDERS, RULES
from locoman.common.scenario_files import load_scenario, resolve
from locoman.common.search_rules import SEARCH_RULES, rule_text, with_search
from locoman.common.statuses import RunStatus
from locoman.coordinator.owners.audit import latest_audit
from locoman.coordinator.queue.runner import run_audit, run_embedded
from locoman.coordinator.reports import family_counts, progress
from locoman.coordinator.store.db import open_reader, open_store

RESULTS = Path(__file__).parent / "results"
FINISHED = (RunStatus.DONE, RunStatus.EXHAUSTED)
PROGRESS_EVERY_S = 30.0

#: the ``[search]`` keys a run may override, with their valid values
OVERRIDES = SEARCH_RULES


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", action="append", help="repeatable; default both")
    ap.add_argument("--seeds", type=int, default=2, help="seeds 0..N-1 (default 2)")
    ap.add_argument("--db", type=Path, default=Path("table2"), help="folder of the run files")
    ap.add_argument("--workers", type=int, default=None, help="default: CPU count")
    ap.add_argument(
        "--rules",
        choices=tuple(RULES),
        default="paper",
        help="the [search] preset every scenario starts from (default: paper, Table II's "
        "setting); --expansion, --order and --goal-only-at-limit override it",
    )
    ap.add_argument(
        "--expansion",
        action="append",
        default=[],
        metavar="[SCENARIO=]RULE",
        help="full | widening, for every scenario or one (repeatable); default: the preset's",
    )
    ap.add_argument(
        "--order",
        action="append",
        default=[],
        metavar="[SCENARIO=]RULE",
        help=f"successor order {' | '.join(ORDERS)}, as --expansion; default: the preset's",
    )
    ap.add_argument(
        "--goal-only-at-limit",
        action="append",
        default=[],
        metavar="[SCENARIO=]true|false",
        help="one step above the depth limit only goal modes, as --expansion; default: preset",
    )
    ap.add_argument("--iterations", type=int, default=None, help="default: the scenario's")
    ap.add_argument("--audit", type=int, default=50, help="pruned goal prefixes; 0 = skip")
    ap.add_argument("--solver", choices=("real", "instant"), default="real")
    ap.add_argument(
        "--simulate",
        action="store_true",
        help="roll every validated solution out in MuJoCo; adds the executed row",
    )
    ap.add_argument("--out", type=Path, default=None, help="default: bench/results/table2.json")
    ap.add_argument("--json", action="store_true", help="print the JSON instead of the table")
    ap.add_argument(
        "--reuse-only",
        action="store_true",
        help="start no search and no audit: the table of the finished runs in --db",
    )
    args = ap.parse_args(argv)
    args.scenario = args.scenario or ["scenario1", "scenario2"]
    args.expansion = per_scenario(ap, "expansion", args.expansion)
    args.order = per_scenario(ap, "order", args.order)
    args.goal_only_at_limit = per_scenario(ap, "goal_only_at_limit", args.goal_only_at_limit)
    if args.seeds < 1:
        ap.error("--seeds must be at least 1")
    if args.out is None:
        name = "table2.json" if args.solver == "real" else f"table2_{args.solver}.json"
        args.out = RESULTS / name
    return args


def per_scenario(ap: argparse.ArgumentParser, key: str, given: list[str]) -> dict:
    """``--expansion`` / ``--order`` / ``--goal-only-at-limit`` values -> {scenario or None
    (every scenario): rule}."""
    out: dict[str | None, str] = {}
    for item in given:
        name, _, rule = item.rpartition("=")
        if rule not in OVERRIDES[key]:
            flag = key.replace("_", "-")
            ap.error(f"--{flag} {item}: the rule must be one of {', '.join(OVERRIDES[key])}")
        out[name or None] = rule
    return out


def say(*parts: object) -> None:
    """Progress on stderr, so ``--json`` keeps stdout clean."""
    print(*parts, file=sys.stderr, flush=True)


# --- the scenario file of a run ---------------------------------------------------------


def scenario_source(name: str, wanted: dict[str, str | None], folder: Path, rules: str):
    """(what run_embedded gets, label): the packaged file, or a copy of it in ``folder``
    whose ``[search]`` lines ask for another expansion rule, successor order or goal-only
    rule than the file's: ``rules``' preset with ``wanted`` over it. The label is the
    expansion rule, with ``-<order>`` when the order is not the paper's and ``-goalonly``
    when goal-only at the limit is on."""
    path = resolve(name)
    search = load_scenario(path).search
    own = {key: rule_text(getattr(search, key)) for key in OVERRIDES}
    chosen = {key: wanted.get(key) or rule_text(RULES[rules][key]) for key in OVERRIDES}
    label = chosen["expansion"] + ("" if chosen["order"] == "random" else f"-{chosen['order']}")
    label += "-goalonly" if chosen["goal_only_at_limit"] == "true" else ""
    if chosen == own:
        return name, label
    body = with_search(path.read_text(encoding="utf-8"), str(path), **chosen)
    out = folder / f"{path.stem}-{label}.toml"
    out.write_text(body, encoding="utf-8")
    return out, label


# --- one (scenario, seed) ---------------------------------------------------------------


def finished_run(db: Path, seed: int, iterations: int, simulate: bool = False) -> int | None:
    """The id of a finished run of this seed, budget and ``--simulate`` in ``db``, if any."""
    if not db.exists():
        return None
    engine = open_store(db)  # upgrades an older file it knows; otherwise StoreError, kept
    try:
        with engine.connect() as conn:
            row = conn.execute(
                text(
                    "SELECT id FROM runs WHERE seed = :s AND iterations = :i "
                    "AND status IN (:done, :exhausted) AND simulate = :sim "
                    "ORDER BY id DESC LIMIT 1"
                ),
                {"s": seed, "i": iterations, "done": FINISHED[0], "exhausted": FINISHED[1],
                 "sim": simulate},
            ).first()  # fmt: skip
    finally:
        engine.dispose()
    return None if row is None else int(row[0])


def remove_db(db: Path) -> None:
    """The database with its WAL files and the wall-time note beside it."""
    siblings = (db.with_name(db.name + "-wal"), db.with_name(db.name + "-shm"))
    for p in (db, *siblings, db.with_suffix(".json")):
        p.unlink(missing_ok=True)


def progress_printer(label: str):
    last = [time.monotonic()]  # the first line after PROGRESS_EVERY_S

    def show(p: dict) -> None:
        now = time.monotonic()
        if now - last[0] >= PROGRESS_EVERY_S:
            last[0] = now
            say(
                f"  {label}: {p['iterations']}/{p['budget']} expansions, "
                f"{p['validated']} validated, {p['elapsed_s']:.0f} s"
            )

    return show


def search(source, db: Path, seed: int, iterations: int, args, label: str) -> int:
    """Run one search into a fresh ``db`` and note its wall time beside it."""
    remove_db(db)
    t0 = time.perf_counter()
    summary = run_embedded(
        source,
        iterations=iterations,
        seed=seed,
        workers=args.workers,
        db=db,
        solver=args.solver,
        on_progress=progress_printer(label),
        use_cache=False,
        simulate=args.simulate,
    )
    side = {"run_id": summary["run_id"], "wall_s": time.perf_counter() - t0}
    side["workers"] = summary["workers"]
    db.with_suffix(".json").write_text(json.dumps(side, indent=1))
    return summary["run_id"]


def reused_audit(db: Path, run_id: int) -> dict | None:
    """The run's newest finished audit, or None."""
    engine = open_reader(db)
    try:
        with engine.connect() as conn:
            summary = latest_audit(conn, run_id)
    finally:
        engine.dispose()
    return None if summary is None else summary | {"reused": True}


def audit(db: Path, run_id: int, seed: int, args) -> dict | None:
    """The run's newest finished audit if it has enough verdicts, else a new one."""
    if args.audit <= 0:
        return None
    summary = reused_audit(db, run_id)
    if summary is not None and summary["audited"] >= min(args.audit, summary["candidates"]):
        return summary
    fresh = run_audit(
        db, run_id, count=args.audit, seed=seed, workers=args.workers, solver=args.solver
    )
    fresh.pop("verdicts", None)  # the rows stay in the database; same keys as a reused one
    return fresh | {"reused": False}


def solver_converged(db: Path, run_id: int) -> int:
    """TO solves whose NLP solver reported convergence (validated or not)."""
    from locoman.workers.trajopt.nlp_solvers import SUCCESS

    engine = open_reader(db)
    try:
        with engine.connect() as conn:
            marks = ", ".join(f":s{k}" for k in range(len(SUCCESS)))
            binds = {f"s{k}": s for k, s in enumerate(SUCCESS)} | {"r": run_id}
            sql = f"SELECT count(*) FROM solutions WHERE run_id = :r AND status IN ({marks})"
            return int(conn.execute(text(sql), binds).scalar())
    finally:
        engine.dispose()


def run_row(db: Path, run_id: int, seed: int, reused: bool) -> dict:
    """Everything Table II and its footnotes need from one run's database."""
    engine = open_reader(db)
    try:
        with engine.connect() as conn:
            run = conn.execute(
                text("SELECT status, iterations, iterations_done FROM runs WHERE id = :r"),
                {"r": run_id},
            ).one()
            families = family_counts(conn, run_id)
            figures = progress(conn, run_id)
    finally:
        engine.dispose()
    side_file = db.with_suffix(".json")
    side = json.loads(side_file.read_text()) if side_file.exists() else {}
    if side.get("run_id") != run_id:
        side = {}
    return {
        "seed": seed,
        "db": str(db),
        "run_id": run_id,
        "reused": reused,
        "status": run.status,
        "budget": run.iterations,
        "expansions": run.iterations_done,
        "iterations_paper": run.iterations_done,  # one iteration = one expansion (doc)
        "wall_s": side.get("wall_s"),
        "workers": side.get("workers"),
        **metrics(db, run_id),
        "solver_converged": solver_converged(db, run_id),
        "retries": figures["retries"],
        "retries_validated": figures["retries_validated"],
        # None for a run without --simulate: no rollout, no figure
        "simulated": figures["simulated"] if figures["simulate"] else None,
        "executed": figures["executed"] if figures["simulate"] else None,
        "families": families,
    }


def one_run(name: str, source, expansion: str, seed: int, args) -> dict | None:
    """One (scenario, seed): reused or run, then audited; None if ``--reuse-only`` finds
    no finished run."""
    iterations = args.iterations
    if iterations is None:
        iterations = load_scenario(source).search.iterations
    sim = "-sim" if args.simulate else ""
    db = args.db / f"{Path(name).stem}-{expansion}{sim}-seed{seed}.db"
    label = f"{Path(name).stem} {expansion}{sim} seed {seed}"
    run_id = finished_run(db, seed, iterations, args.simulate)
    reused = run_id is not None
    if reused:
        say(f"{label}: reused {db} (run {run_id})")
    elif args.reuse_only:
        say(f"{label}: no finished run in {db}; left out (--reuse-only)")
        return None
    else:
        say(f"{label}: {iterations} expansions into {db}")
        run_id = search(source, db, seed, iterations, args, label)
    row = run_row(db, run_id, seed, reused)
    row["audit"] = reused_audit(db, run_id) if args.reuse_only else audit(db, run_id, seed, args)
    row["false_negative_rate"] = (row["audit"] or {}).get("false_negative_rate")
    return row


# --- main -------------------------------------------------------------------------------


def measure(args: argparse.Namespace) -> dict:
    args.db.mkdir(parents=True, exist_ok=True)
    scenarios = {}
    for name in args.scenario:
        wanted = {
            key: getattr(args, key).get(name, getattr(args, key).get(None)) for key in OVERRIDES
        }
        source, expansion = scenario_source(name, wanted, args.db, args.rules)
        runs = [one_run(name, source, expansion, seed, args) for seed in range(args.seeds)]
        runs = [r for r in runs if r is not None]
        scenarios[name] = aggregate(runs)
    return {
        "args": {k: str(v) if isinstance(v, Path) else v for k, v in vars(args).items()},
        "measured": datetime.now(UTC).isoformat(timespec="seconds"),
        "paper": PAPER,
        "scenarios": scenarios,
    }


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        result = measure(args)
    except LocomanError as exc:
        say(f"error: {exc}")
        return 2
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1))
    print(json.dumps(result, indent=1) if args.json else table(result))
    say(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
