"""Options and output helpers shared by the search commands (``search``, ``reading``)."""

from __future__ import annotations

import os
import shlex
import sys
import time
from contextlib import nullcontext

import typer

from locoman.common.errors import LocomanError
from locoman.common.modes import sequence_label
from locoman.common.scenario import EXPANSIONS, ORDERS, RULES
from locoman.common.statuses import RunStatus
from locoman.coordinator import reports, store
from locoman.coordinator.cli.progress import RunProgress

DB_HELP = "Database: a path (default ./locoman.db) or an SQLAlchemy URL."
ZENOH_CONFIG_HELP = (
    "Zenoh's own JSON5 config (TLS, user/password, access control); "
    "mode, endpoints and scouting stay ours. See deploy/README.md."
)
db_option = typer.Option(store.DEFAULT_DB, "--db", help=DB_HELP)
json_option = typer.Option(False, "--json", help="Print one JSON document.")
no_cache_option = typer.Option(
    False,
    "--no-cache",
    help="Neither read nor write the shared result cache: every job is solved (benchmarks).",
)
simulate_option = typer.Option(
    False,
    "--simulate",
    help="Roll every validated solution out in MuJoCo (a sim job on a to/any worker); the "
    "run ends when the last rollout is in. `locoman solutions` shows each verdict.",
)

rules_option = typer.Option(
    None,
    "--rules",
    help=f"Search rules preset instead of the file's [search] rules: {' | '.join(RULES)} "
    "(paper: the paper's Table II setting). --order, --expansion and --goal-only-at-limit "
    "override it.",
)
order_option = typer.Option(
    None,
    "--order",
    help=f"Successor order instead of the file's [search] order: {' | '.join(ORDERS)}.",
)
expansion_option = typer.Option(
    None,
    "--expansion",
    help=f"Expansion rule instead of the file's [search] expansion: {' | '.join(EXPANSIONS)}.",
)
goal_only_option = typer.Option(
    None,
    "--goal-only-at-limit/--all-at-limit",
    help="One step above the depth limit try only goal modes (or all of Γ, the paper's), "
    "instead of the file's [search] goal_only_at_limit.",
)


def warn(run_params) -> None:
    """The door's warnings of a run's scene, one ``warning:`` line each on stderr."""
    for message in run_params.warnings:
        typer.echo(f"warning: {run_params.scenario.source}: {message}", err=True)


def search_rules(
    order: str | None, expansion: str | None, goal_only: bool | None, rules: str | None = None
) -> dict:
    """The ``[search]`` rules a command line chose (None: the file's)."""
    return {
        "rules": rules,
        "order": order,
        "expansion": expansion,
        "goal_only_at_limit": goal_only,
    }


def interrupt(_signum: int, _frame: object) -> None:
    raise KeyboardInterrupt


def db_arg(db: str) -> str:
    """`` --db DB`` for a command line a hint prints, empty for the default database."""
    return "" if str(db) == str(store.DEFAULT_DB) else f" --db {shlex.quote(str(db))}"


def reader(db: str):
    """A read-only engine: readers never need write access to the database."""
    return store.open_reader(db)


def rules_text(rules: dict | None) -> str:
    """``discovery: expansion widening (k 1, α 0.5), order stance, goal modes only at the
    limit`` (``common.search_rules.rules_summary``)."""
    return reports.rules_summary(rules)


def sim_text(p: dict) -> str:
    """``executed 7 of 9 simulated`` (and the sim jobs still open or failed for good)."""
    out = f"executed {p['executed']} of {p['simulated']} simulated"
    if p["sim_pending"]:
        out += f", {p['sim_pending']} pending"
    if p["sim_failed"]:
        out += f", {p['sim_failed']} sim jobs failed"
    return out


def run_line(p: dict) -> str:
    """A run's progress in one line (``status``); its rules are ``run_lines``' second."""
    return (
        f"run {p['run_id']} {p['scenario']} {p['status']:<9} iter {p['iterations']}/"
        f"{p['budget']}  feasible {p['feasible']}  pruned {p['pruned']}  in flight "
        f"{p['jobs_in_flight']}  validated {p['validated']}/{p['solutions']}  "
        + (f"{sim_text(p)}  " if p.get("simulate") else "")
        + f"elapsed {p['elapsed_s']:.1f}s  "
        + (f"retries {p['retries_validated']}/{p['retries']}  " if p.get("retries") else "")
        + (f"cache hits {p['cache_hits']}" if p["use_cache"] else "cache off")
    )


def run_lines(p: dict) -> list[str]:
    """``status``'s lines of a run: its progress, its search rules (with depth and seed)
    and, for a test solver's results, the fake banner."""
    out = [
        run_line(p) + (f"  ({p['reason']})" if p["status"] == RunStatus.FAILED else ""),
        f"  rules {rules_text(p.get('search_rules'))}; depth {p['depth']}, seed {p['seed']}",
    ]
    banner = reports.fake_banner(p.get("solvers", ()))
    return out + ([f"  {banner}"] if banner else [])


#: how long a follower waits for a live coordinator on the database before it gives up
#: (``LOCOMAN_NO_COORDINATOR_S``) [s]
NO_COORDINATOR_S = 10.0
OPEN = (RunStatus.QUEUED, RunStatus.RUNNING)


class CoordinatorWatch:
    """Open runs that no live coordinator serves for ``NO_COORDINATOR_S`` (the
    environment's ``LOCOMAN_NO_COORDINATOR_S``) end a wait with one error line."""

    def __init__(self, db: str) -> None:
        self.db = db
        self.patience = float(os.environ.get("LOCOMAN_NO_COORDINATOR_S", NO_COORDINATOR_S))
        self.alone_since: float | None = None

    def check(self, conn, what: str) -> None:
        """Called once per poll while something is open; raises once it waited too long."""
        c = reports.coordinator_status(conn)
        if c is not None and c["live"]:
            self.alone_since = None
            return
        self.alone_since = self.alone_since or time.monotonic()
        if time.monotonic() - self.alone_since > self.patience:
            raise LocomanError(
                f"no live coordinator holds {self.db} ({what}): start one with "
                f"`locoman coordinator{db_arg(self.db)}`"
            )


def follow(db: str, run_id: int, live: bool) -> dict:
    """Poll a run until it ends (``submit --wait``, ``status RUN --watch``); an open run
    that no live coordinator serves (``CoordinatorWatch``) is an error, not a wait."""
    engine = reader(db)
    watch = CoordinatorWatch(db)
    try:
        with RunProgress() if live else nullcontext() as bar:
            while True:
                with engine.connect() as conn:
                    p = reports.progress(conn, run_id)
                    if bar is not None:
                        bar.show(p)
                    if p["status"] not in OPEN:
                        break
                    watch.check(conn, f"run {run_id} stays {p['status']}")
                time.sleep(0.5)
        if live:
            sys.stderr.write(f"{p['reason']}\n")
        return p
    finally:
        engine.dispose()


def watch_all(db: str, lines) -> None:
    """``status --watch`` without RUN: every run's line (``lines(conn)``), again every
    ``LOCOMAN_WATCH_EVERY`` s (default 2) while a run is queued or running, and as long
    as a live coordinator serves them (``CoordinatorWatch``)."""
    every = float(os.environ.get("LOCOMAN_WATCH_EVERY", 2.0))
    engine = reader(db)
    watch = CoordinatorWatch(db)
    try:
        while True:
            with engine.connect() as conn:
                typer.echo(lines(conn) + "\n")
                n_open = len(store.run_ids(conn, OPEN))
                if n_open == 0:
                    return
                watch.check(conn, f"open runs: {n_open}")
            time.sleep(every)
    finally:
        engine.dispose()


SOLUTION_HEADER = (
    f"  {'id':<5} {'verdict':<9} {'J':>9} {'J_kin':>9} {'J_TO':>9} {'TO [s]':>7}  "
    f"{'solver':<10} {'sim':<12} family"
)


def solution_lines(s: dict) -> list[str]:
    """One solution of ``locoman solutions``: its figures under ``SOLUTION_HEADER``, the
    failure reason of one that did not validate, its modes in short form."""
    verdict = "validated" if s["validated"] else "failed"
    out = [
        f"  #{s['id']:<4} {verdict:<9} {s['cost']:>9.4g} {s['j_kin'] or 0:>9.3g} "
        f"{s['j_to'] or 0:>9.3g} {s['solve_time_s'] or 0:>7.1f}  {s['solver']:<10} "
        f"{s['sim']:<12} {s['family'] or reports.UNLABELLED}"
    ]
    if s.get("reason"):
        out.append(f"        why: {s['reason']}")
    return out + [f"        {s.get('sequence') or ' ; '.join(s['modes'])}"]


def print_solutions(
    db: str, run_id: int, validated: bool = False, failed: bool = False, limit: int | None = None
) -> None:
    """The solutions of a run (``reports.pick_solutions`` of them), two lines each (three
    for a failed one: why); ``sim``: the MuJoCo verdict (``executed``, the first failing
    criterion, ``-`` when not simulated). A test solver's results open with the banner."""
    engine = reader(db)
    with engine.connect() as conn:
        sols = reports.list_solutions(conn, run_id)
        families = reports.family_counts(conn, run_id)
        banner = reports.fake_banner(reports.progress(conn, run_id)["solvers"])
        lost = reports.failed_to_jobs(conn, run_id)
        scenario = reports.run_scenario(conn, run_id) if lost else None
    engine.dispose()
    if banner:
        typer.echo(banner)
    n_ok = sum(s["validated"] for s in sols)
    shown = reports.pick_solutions(sols, validated, failed, limit)
    more = f", {len(shown)} shown" if len(shown) < len(sols) else ""
    more += f"; {len(lost)} TO jobs failed for good" if lost else ""
    typer.echo(f"run {run_id}: {n_ok} validated of {len(sols)}{more}")
    if families:
        typer.echo("  families: " + ", ".join(f"{k} ×{n}" for k, n in families.items()))
    if shown:
        typer.echo(SOLUTION_HEADER)
    for s in shown:
        typer.echo("\n".join(solution_lines(s)))
    if lost and (failed or not validated):
        typer.echo(f"  {len(lost)} TO jobs failed for good, without a solution:")
    for j in lost if failed or not validated else ():
        retry = ", a retry" if j["retry"] else ""
        typer.echo(f"  job {j['job_id']} (node {j['node_id']}{retry}): {j['reason']}")
        typer.echo(f"        {sequence_label(j['modes'], scenario)}")
