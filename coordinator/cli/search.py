"""The search commands: coordinator, submit, status, solutions, export, query, run.

Thin Typer faces over ``coordinator.service``, ``coordinator.store`` and
``coordinator.runner``. ``--db`` takes a path (default ``./locoman.db``) or any
SQLAlchemy URL. ``submit`` writes the ``runs`` row directly; the coordinator on the
same database picks it up within half a second.
"""

from __future__ import annotations

import logging
import signal
import sys
import time
from contextlib import nullcontext

import typer

from common.clitools import emit_json, guarded
from common.errors import StoreError
from common.transport import DEFAULT_CLUSTER, DEFAULT_ENDPOINT, check_endpoint
from coordinator import reports, store
from coordinator.cli.progress import RunProgress

DB_HELP = "Database: a path (default ./locoman.db) or an SQLAlchemy URL."
_db = typer.Option(store.DEFAULT_DB, "--db", help=DB_HELP)
_json = typer.Option(False, "--json", help="Print one JSON document.")


def register(app: typer.Typer) -> None:
    """Add the search commands to ``app``."""
    for fn in (coordinator, submit, status, solutions, export, query, run):
        app.command(fn.__name__)(fn)


def _interrupt(_signum: int, _frame: object) -> None:
    raise KeyboardInterrupt


def _ro(db: str):
    return store.make_engine(db, readonly=True)


def _line(p: dict) -> str:
    return (
        f"run {p['run_id']} {p['scenario']} {p['status']:<9} iter {p['iterations']}/"
        f"{p['budget']}  feasible {p['feasible']}  pruned {p['pruned']}  in flight "
        f"{p['jobs_in_flight']}  validated {p['validated']}/{p['solutions']}  "
        f"elapsed {p['elapsed_s']:.1f}s"
    )


@guarded
def coordinator(
    db: str = _db,
    listen: str = typer.Option(DEFAULT_ENDPOINT, help="Zenoh endpoint the router listens on."),
    cluster: str = typer.Option(DEFAULT_CLUSTER, help="Cluster name: keys locoman/<cluster>/…"),
    lease_kin: float = typer.Option(120.0, help="Lease of a kinematic job [s]."),
    lease_to: float = typer.Option(1800.0, help="Lease of a trajectory job [s]."),
    max_attempts: int = typer.Option(3, min=1, help="Attempts per job before it fails."),
) -> None:
    """Run the coordinator in the foreground (Ctrl-C stops it; runs resume on restart)."""
    from coordinator.service import Coordinator

    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s: %(message)s")
    check_endpoint(listen)
    coord = Coordinator(
        db, listen, cluster, lease_s={"kin": lease_kin, "to": lease_to}, max_attempts=max_attempts
    )
    signal.signal(signal.SIGTERM, _interrupt)
    coord.open()
    typer.echo(
        f"coordinator: db {store.db_url(db)}, listening on {listen}, cluster {cluster}", err=True
    )
    try:
        coord.serve()
    except KeyboardInterrupt:
        typer.echo("coordinator: stopped", err=True)
    finally:
        coord.close()


@guarded
def submit(
    scenario: str = typer.Argument(..., help="Scenario name (scenario1) or path to a .toml."),
    iterations: int = typer.Option(None, help="Iteration budget (default: the scenario's)."),
    depth: int = typer.Option(None, help="Depth limit (default: the scenario's)."),
    seed: int = typer.Option(None, help="Seed of the expansion order (default: scenario's)."),
    db: str = _db,
    wait: bool = typer.Option(False, "--wait", help="Wait until the run ends, show progress."),
    json_: bool = _json,
) -> None:
    """Queue a search run in the database and print its id (a coordinator runs it)."""
    from coordinator.service import submit_run

    engine = store.open_store(db)
    run_id = submit_run(engine, scenario, iterations=iterations, depth=depth, seed=seed)
    engine.dispose()
    if not wait:
        if json_:
            emit_json({"run_id": run_id})
        else:
            typer.echo(run_id)
        return
    typer.echo(f"submitted run {run_id}", err=True)
    p = _follow(db, run_id, live=not json_)
    if json_:
        emit_json(p)
    else:
        _print_solutions(db, run_id)


def _follow(db: str, run_id: int, live: bool) -> dict:
    engine = _ro(db)
    try:
        with RunProgress() if live else nullcontext() as bar:
            while True:
                with engine.connect() as conn:
                    p = reports.progress(conn, run_id)
                if bar is not None:
                    bar.update(p)
                if p["status"] not in ("queued", "running"):
                    break
                time.sleep(0.5)
        if live:
            sys.stderr.write(f"{p['reason']}\n")
        return p
    finally:
        engine.dispose()


@guarded
def status(
    run_id: int = typer.Argument(None, metavar="[RUN]", help="Run id (default: every run)."),
    db: str = _db,
    json_: bool = _json,
    watch: bool = typer.Option(False, "--watch", help="Refresh the line until the run ends."),
) -> None:
    """Progress of a run: iterations, feasible/pruned nodes, jobs in flight, solutions."""
    if run_id is not None and watch and not json_:
        _follow(db, run_id, live=True)
        return
    engine = _ro(db)
    with engine.connect() as conn:
        ids = (
            [run_id]
            if run_id is not None
            else store.run_ids(conn, ("queued", "running", "done", "exhausted"))
        )
        runs = [reports.progress(conn, i) for i in ids]
    engine.dispose()
    if json_:
        emit_json(runs[0] if run_id is not None else runs)
        return
    for p in runs:
        typer.echo(_line(p))


def _print_solutions(db: str, run_id: int) -> None:
    engine = _ro(db)
    with engine.connect() as conn:
        sols = reports.list_solutions(conn, run_id)
    engine.dispose()
    typer.echo(f"run {run_id}: {sum(s['converged'] for s in sols)} validated of {len(sols)}")
    for s in sols:
        mark = "validated" if s["converged"] else "failed   "
        typer.echo(
            f"  #{s['id']:<4} {mark} J {s['cost']:.4g} (kin {s['j_kin'] or 0:.3g}, "
            f"TO {s['j_to'] or 0:.3g})  {s['solve_time_s'] or 0:.1f}s"
        )
        for k, mode in enumerate(s["modes"]):
            typer.echo(f"        c{k}: {mode}")


@guarded
def solutions(
    run_id: int = typer.Argument(..., metavar="RUN", help="Run id."),
    db: str = _db,
    json_: bool = _json,
) -> None:
    """Trajectory-optimisation results of a run, validated first, best J first."""
    if json_:
        engine = _ro(db)
        with engine.connect() as conn:
            emit_json(reports.list_solutions(conn, run_id))
        engine.dispose()
        return
    _print_solutions(db, run_id)


@guarded
def export(
    solution_id: int = typer.Argument(..., help="Solution id (see locoman solutions)."),
    file: str = typer.Argument(..., help="Output .npz file (the trajectory contract)."),
    db: str = _db,
) -> None:
    """Write a solution's trajectory to an .npz file (t, q, v, h, object_pose, ...)."""
    if not file.endswith(".npz"):
        raise StoreError(f"{file}: the export file must end in .npz")
    engine = _ro(db)
    with engine.connect() as conn:
        traj = reports.solution_trajectory(conn, solution_id)
    engine.dispose()
    traj.save(file)
    typer.echo(f"wrote {file} ({', '.join(sorted(traj.to_arrays()))})")


@guarded
def query(
    sql: str = typer.Argument(..., help="One read-only SQL statement (SELECT/WITH/EXPLAIN)."),
    db: str = _db,
    json_: bool = _json,
) -> None:
    """Run a read-only SQL query on the search database (writes are refused)."""
    columns, rows = reports.readonly_query(db, sql)
    if json_:
        emit_json([dict(zip(columns, r, strict=True)) for r in rows])
        return
    typer.echo("\t".join(columns))
    for r in rows:
        typer.echo("\t".join("" if v is None else str(v) for v in r))


@guarded
def run(
    scenario: str = typer.Argument(..., help="Scenario name (scenario1) or path to a .toml."),
    iterations: int = typer.Option(None, help="Iteration budget (default: the scenario's)."),
    seed: int = typer.Option(None, help="Seed of the expansion order (default: scenario's)."),
    depth: int = typer.Option(None, help="Depth limit (default: the scenario's)."),
    workers: int = typer.Option(None, min=1, help="Worker processes (default: CPU count)."),
    db: str = _db,
    solver: str = typer.Option(
        "real", help="real | instant | sleep:S (the last two only for tests and benchmarks)."
    ),
    json_: bool = _json,
) -> None:
    """Embedded search: local coordinator + workers, submit, progress, summary, stop."""
    from coordinator.runner import run_embedded
    from workers.handlers import resolve

    resolve(solver)

    signal.signal(signal.SIGTERM, _interrupt)
    try:
        with RunProgress() if not json_ else nullcontext() as bar:
            summary = run_embedded(
                scenario,
                iterations=iterations,
                seed=seed,
                depth=depth,
                workers=workers,
                db=db,
                solver=solver,
                on_progress=None if bar is None else bar.update,
            )
    except KeyboardInterrupt:
        typer.echo(
            "interrupted: workers and coordinator stopped; the run resumes with "
            "`locoman coordinator` on the same --db",
            err=True,
        )
        raise typer.Exit(130) from None
    if json_:
        emit_json(summary)
        return
    sys.stderr.write(f"{summary['reason']}\n")
    typer.echo(
        f"run {summary['run_id']}: {summary['iterations']} iterations, "
        f"{summary['feasible']} feasible / {summary['pruned']} pruned nodes, "
        f"kin {summary['kin_time_s']:.1f}s, TO {summary['to_time_s']:.1f}s, "
        f"wall {summary['elapsed_s']:.1f}s, {summary['workers']} workers"
    )
    _print_solutions(db, summary["run_id"])
