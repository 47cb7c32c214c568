"""The commands that only read: status, workers, solutions, query (export: ``cli.export``).

They open the database read-only (``coordinator.store.db``: ``mode=ro``, or ``immutable=1``
in a directory they cannot write), so they work without write access and cannot
change it. ``--json`` prints one complete document; blobs appear as their size and
sha256 (or base64 with ``query --blobs``).
"""

from __future__ import annotations

import time

import typer

from locoman.common.clitools import blob_json, emit_json, guarded
from locoman.common.errors import LocomanError
from locoman.common.statuses import RunStatus
from locoman.coordinator import reports, store
from locoman.coordinator.cli.options import (
    db_arg,
    db_option,
    follow,
    json_option,
    print_solutions,
    reader,
    run_line,
    watch_all,
)
from locoman.coordinator.store.schema import RUN_STATUSES


def register(app: typer.Typer) -> None:
    """Add the read-only commands to ``app``."""
    for fn in (status, workers, solutions, query):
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
    run_id: int = typer.Argument(None, metavar="[RUN]", help="Run id (default: every run)."),
    db: str = db_option,
    json_: bool = json_option,
    watch: bool = typer.Option(
        False, "--watch", help="Refresh until the run (or, without RUN, every run) ends."
    ),
) -> None:
    """Runs (iterations, nodes, jobs, solutions) and the coordinator with its counters.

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
        p = reports.progress(conn, i)
        out.append(run_line(p) + (f"  ({p['reason']})" if p["status"] == RunStatus.FAILED else ""))
    live_workers = reports.worker_list(conn)
    out.append(_coordinator_line(reports.coordinator_status(conn), len(live_workers)))
    return out


@guarded
def workers(
    db: str = db_option,
    all_: bool = typer.Option(False, "--all", help="Also list workers that left."),
    json_: bool = json_option,
) -> None:
    """Workers connected to the coordinator of this database: kind, host, pid, job, counts.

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
) -> None:
    """Trajectory-optimisation results of a run, validated first, best J first, each with
    its MuJoCo verdict ("sim": executed, the first failing criterion, or - if not simulated).

    \b
    Example: locoman solutions 1 --families
    """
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
        emit_json(sols)
        return
    print_solutions(db, run_id)


def _cell(v: object) -> str:
    if v is None:
        return ""
    if isinstance(v, bytes | bytearray | memoryview):
        b = blob_json(v)
        return f"<blob {b['bytes']} bytes sha256:{b['sha256'][:16]}>"
    return str(v)


@guarded
def query(
    sql: str = typer.Argument(..., help="One read-only SQL statement (SELECT/WITH/EXPLAIN)."),
    db: str = db_option,
    json_: bool = json_option,
    blobs: bool = typer.Option(
        False, "--blobs", help="With --json: blobs in full (base64), not size + sha256."
    ),
) -> None:
    """Run a read-only SQL query on the search database (writes are refused).

    \b
    Example: locoman query "SELECT status, count(*) FROM nodes GROUP BY status"
    """
    columns, rows = reports.readonly_query(db, sql)
    if json_:
        emit_json([dict(zip(columns, r, strict=True)) for r in rows], blobs=blobs)
        return
    typer.echo("\t".join(columns))
    for r in rows:
        typer.echo("\t".join(_cell(v) for v in r))
