"""The commands that only read: status, workers, solutions, query, schema (export:
``cli.export``).

They open the database read-only (``coordinator.store.db``: ``mode=ro``, or ``immutable=1``
in a directory they cannot write), so they work without write access and cannot
change it. ``--json`` prints one complete document; blobs appear as their size and
sha256 (or base64 with ``query --blobs``).
"""

from __future__ import annotations

import sys
import time

import typer

from locoman.common.clitools import ROW_FORMATS, emit_json, guarded, render_rows
from locoman.common.errors import LocomanError
from locoman.coordinator import reports, store
from locoman.coordinator.cli.options import (
    db_arg,
    db_option,
    follow,
    json_option,
    print_solutions,
    reader,
    run_lines,
    watch_all,
)
from locoman.coordinator.store.query import QUERY_HELP
from locoman.coordinator.store.schema import RUN_STATUSES


def register(app: typer.Typer) -> None:
    """Add the read-only commands to ``app``."""
    for fn in (status, workers, solutions, query, schema):
        app.command(fn.__name__)(fn)


def _coordinator_line(c: dict | None, n_workers: int) -> str:
    if c is None:
        return "coordinator: none has run on this database yet"
    if c["released_at"] is not None:
        state = f"stopped {time.time() - c['released_at']:.0f} s ago"
    elif c["live"]:
        state = f"live, heartbeat {c['heartbeat_age_s']:.1f} s ago, {n_workers} workers"
    else:
        state = f"not heartbeating for {c['heartbeat_age_s']:.0f} s (stale)"
    counters = c["counters"]
    wire = ", ".join(
        f"{k.replace('_', ' ')} {counters.get(k, 0)}"
        for k in ("bad_messages", "rejected_results", "ready_not_live", "bad_liveliness")
    )
    return (
        f"coordinator {c['holder']} ({c['purpose']}, host {c['host']}, pid {c['pid']}): "
        f"{state}; {wire}"
    )


@guarded
def status(
    run_id: int = typer.Argument(None, metavar="RUN", help="Run id (default: every run)."),
    db: str = db_option,
    json_: bool = json_option,
    watch: bool = typer.Option(
        False, "--watch", help="Refresh until the run (or, without RUN, every run) ends."
    ),
) -> None:
    """Runs, their rules and progress, and the coordinator.

    Runs (iterations, nodes, jobs, solutions) and the coordinator with its counters.

    \b
    Example: locoman status 1 --watch
    """
    if watch and json_:
        raise LocomanError("--watch refreshes lines on a terminal; --json prints one document")
    if run_id is not None and watch:
        follow(db, run_id, live=True)
        return
    if watch:
        watch_all(db, lambda conn: "\n".join(_status_lines(conn, None)))
        return
    engine = reader(db)
    with engine.connect() as conn:
        if json_:
            ids = [run_id] if run_id is not None else store.run_ids(conn, RUN_STATUSES)
            runs = [reports.progress(conn, i) for i in ids]
            coord = reports.coordinator_status(conn)
            live_workers = reports.worker_list(conn)
        else:
            lines = _status_lines(conn, run_id)
    engine.dispose()
    if json_:
        if run_id is not None:
            emit_json({**runs[0], "coordinator": coord})
        else:
            emit_json({"runs": runs, "coordinator": coord, "workers": live_workers})
        return
    typer.echo("\n".join(lines))


def _status_lines(conn, run_id: int | None) -> list[str]:
    """``status``'s lines: one per run (``run_id``, or every run) and the coordinator's."""
    ids = [run_id] if run_id is not None else store.run_ids(conn, RUN_STATUSES)
    out = []
    for i in ids:
        out += run_lines(reports.progress(conn, i))
    live_workers = reports.worker_list(conn)
    out.append(_coordinator_line(reports.coordinator_status(conn), len(live_workers)))
    return out


@guarded
def workers(
    db: str = db_option,
    all_: bool = typer.Option(False, "--all", help="Also list workers that left."),
    json_: bool = json_option,
) -> None:
    """The workers the coordinator sees live.

    Workers connected to the coordinator of this database: kind, host, pid, job, counts.

    \b
    Example: locoman workers --all
    """
    engine = reader(db)
    with engine.connect() as conn:
        rows = reports.worker_list(conn, include_gone=all_)
    engine.dispose()
    if json_:
        emit_json(rows)
        return
    typer.echo("id\tkind\thost\tpid\tstatus\tcurrent_job\tjobs_done\tjobs_failed\tbad_messages")
    for w in rows:
        cells = [w["id"], w["kind"], w["host"], w["pid"], w["status"], w["current_job"]]
        cells += [w["jobs_done"], w["jobs_failed"], w["bad_messages"]]
        typer.echo("\t".join("" if c is None else str(c) for c in cells))


@guarded
def solutions(
    run_id: int = typer.Argument(..., metavar="RUN", help="Run id."),
    db: str = db_option,
    json_: bool = json_option,
    families: bool = typer.Option(
        False,
        "--families",
        help="Count the validated solutions per behaviour family, each with the command "
        "that plays its best one (with --json: an object family -> count).",
    ),
    validated: bool = typer.Option(False, "--validated", help="Only the validated ones."),
    failed: bool = typer.Option(
        False, "--failed", help="Only the failed ones, each with why (both flags: all)."
    ),
    limit: int = typer.Option(None, "--limit", min=1, help="At most N solutions (the best)."),
) -> None:
    """A run's solutions: validated first, best J first.

    Trajectory-optimisation results of a run, validated first, best J first: J, the
    solver, the MuJoCo verdict ("sim": executed, the first failing criterion, or - if
    not simulated), the family, why a failed one failed, the modes in short form
    (c1 left_hand→box_left: what changed into c1).

    \b
    Example: locoman solutions 1 --failed --limit 5
    """
    if families and (validated or failed or limit is not None):
        raise LocomanError(
            "--families counts every validated solution; drop --validated, --failed and --limit"
        )
    if families:
        engine = reader(db)
        with engine.connect() as conn:
            found = reports.families(conn, run_id)
        engine.dispose()
        if json_:
            emit_json({f["family"]: f["count"] for f in found})
            return
        total = sum(f["count"] for f in found)
        typer.echo(f"run {run_id}: {total} validated solutions in {len(found)} families")
        width = max((len(f["family"]) for f in found), default=0)
        simulated = any(f["simulated"] for f in found)
        for f in found:
            share = f"  executed {f['executed']}/{f['simulated']}" if simulated else ""
            typer.echo(
                f"  {f['count']:>5}  {f['family']:<{width}}{share}  best #{f['best']}: "
                f"locoman show {f['best']}{db_arg(db)}"
            )
        return
    if json_:
        engine = reader(db)
        with engine.connect() as conn:
            sols = reports.list_solutions(conn, run_id)
        engine.dispose()
        emit_json(reports.pick_solutions(sols, validated, failed, limit))
        return
    print_solutions(db, run_id, validated, failed, limit)


@guarded
def query(
    sql: str = typer.Argument(..., metavar="SQL", help=f"One read-only statement: {QUERY_HELP}."),
    db: str = db_option,
    fmt: str = typer.Option(
        None,
        "--format",
        "-f",
        metavar="|".join(ROW_FORMATS),
        help="table: aligned columns, floats to 4 digits, long cells cut; tsv, csv, json: "
        "every value in full (default: table on a terminal, tsv in a pipe or file).",
    ),
    json_: bool = typer.Option(False, "--json", help="The same as --format json."),
    blobs: bool = typer.Option(
        False, "--blobs", help="With json: blobs in full (base64), not size + sha256."
    ),
) -> None:
    """Run one read-only SQL statement on the database.

    Run a read-only SQL query on the search database (writes are refused).

    \b
    Example: locoman query "SELECT status, count(*) FROM nodes GROUP BY status"
    """
    if json_ and fmt not in (None, "json"):
        raise LocomanError(f"--json and --format {fmt}: choose one")
    if fmt is not None and fmt not in ROW_FORMATS:
        raise LocomanError(f"--format: {fmt!r}; valid: {', '.join(ROW_FORMATS)}")
    chosen = "json" if json_ else fmt or ("table" if sys.stdout.isatty() else "tsv")
    columns, rows = reports.readonly_query(db, sql)
    typer.echo(render_rows(columns, rows, chosen, blobs=blobs))


@guarded
def schema(
    table: str = typer.Argument(None, metavar="TABLE", help="One table (default: every table)."),
    json_: bool = json_option,
) -> None:
    """The database's tables and their columns.

    The tables of a search database and their columns: SQL type, NULL allowed, primary
    key, the column referenced (the schema locoman writes; no database needed).

    \b
    Example: locoman schema solutions
    """
    cols = store.describe_schema(table)
    if json_:
        tables: dict[str, list] = {}
        for c in cols:
            tables.setdefault(c.table, []).append(
                {k: v for k, v in vars(c).items() if k != "table"}
            )
        emit_json({"schema_version": store.SCHEMA_VERSION, "tables": tables})
        return
    typer.echo(f"schema version {store.SCHEMA_VERSION}")
    width = max(len(c.name) for c in cols)
    kind = max(len(c.type) for c in cols)
    last = None
    for c in cols:
        if c.table != last:
            typer.echo(f"{c.table}")
            last = c.table
        notes = ["primary key"] if c.primary_key else []
        notes += [] if c.nullable or c.primary_key else ["not null"]
        notes += [f"-> {c.references}"] if c.references else []
        typer.echo(f"  {c.name:<{width}}  {c.type:<{kind}}  {', '.join(notes)}".rstrip())
