"""The commands that start things: coordinator, submit, run, audit.

Thin Typer faces over ``coordinator.queue.service`` and ``coordinator.queue.runner``. Every
parameter is checked (``coordinator.params``, the endpoint and its Zenoh config) before
the database is opened, so a refused command changes nothing. ``--db`` takes a path
(default ``./locoman.db``) or any SQLAlchemy URL. ``submit`` writes the ``runs`` row
directly; the coordinator on the same database picks it up within half a second.
``--no-cache`` (``run``, ``submit``) is stored on the run row: that run neither reads nor
writes the shared result cache (``coordinator.store.cache``). So is ``--simulate``: every
validated solution of that run is rolled out in MuJoCo by a sim job.
"""

from __future__ import annotations

import logging
import signal
import sys
from contextlib import nullcontext

import typer

from locoman.common.clitools import emit_json, guarded
from locoman.common.transport import DEFAULT_CLUSTER, DEFAULT_ENDPOINT, Keys
from locoman.common.zenoh_config import check_endpoint_config
from locoman.coordinator import params, store
from locoman.coordinator.cli.options import (
    ZENOH_CONFIG_HELP,
    db_option,
    expansion_option,
    follow,
    goal_only_option,
    interrupt,
    json_option,
    no_cache_option,
    order_option,
    print_solutions,
    rules_option,
    rules_text,
    search_rules,
    sim_text,
    simulate_option,
    warn,
)
from locoman.coordinator.cli.progress import RunProgress
from locoman.coordinator.store.lease import DEFAULT_STALE_AFTER_S


def register(app: typer.Typer) -> None:
    """Add the search commands to ``app``."""
    for fn in (coordinator, submit, run, audit):
        app.command(fn.__name__)(fn)


@guarded
def coordinator(
    db: str = db_option,
    listen: str = typer.Option(DEFAULT_ENDPOINT, help="Zenoh endpoint the router listens on."),
    cluster: str = typer.Option(DEFAULT_CLUSTER, help="Cluster name: keys locoman/<cluster>/…"),
    lease_kin: float = typer.Option(120.0, help="Lease of a kinematic job [s], > 0."),
    lease_to: float = typer.Option(1800.0, help="Lease of a trajectory job [s], > 0."),
    lease_sim: float = typer.Option(300.0, help="Lease of a MuJoCo rollout job [s], > 0."),
    max_attempts: int = typer.Option(3, help="Attempts per job before it fails (1..100)."),
    db_lease: float = typer.Option(
        DEFAULT_STALE_AFTER_S,
        help="Seconds without a heartbeat after which another coordinator may take this "
        "database over (1..3600).",
    ),
    zenoh_config: str = typer.Option(None, help=ZENOH_CONFIG_HELP),
) -> None:
    """Run the coordinator in the foreground.

    Run the coordinator in the foreground (Ctrl-C stops it; runs resume on restart).

    \b
    Example: locoman coordinator --db locoman.db --listen tcp/127.0.0.1:7447
    """
    from locoman.coordinator.queue.service import Coordinator

    lease_s = params.coordinator_params(lease_kin, lease_to, max_attempts, db_lease, lease_sim)
    check_endpoint_config(listen, "listen", zenoh_config)
    Keys(cluster)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s: %(message)s")
    coord = Coordinator(
        db,
        listen,
        cluster,
        lease_s=lease_s,
        max_attempts=max_attempts,
        db_lease_s=db_lease,
        zenoh_config=zenoh_config,
    )
    signal.signal(signal.SIGTERM, interrupt)
    coord.open()
    typer.echo(
        f"coordinator {coord.lease.holder}: db {store.db_url(db)}, listening on {listen}, "
        f"cluster {cluster}",
        err=True,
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
    seed: int = typer.Option(
        None, help="Seed of the expansion order, 0..2**63-1 (default: scenario's)."
    ),
    rules: str = rules_option,
    order: str = order_option,
    expansion: str = expansion_option,
    goal_only_at_limit: bool = goal_only_option,
    db: str = db_option,
    wait: bool = typer.Option(False, "--wait", help="Wait until the run ends, show progress."),
    no_cache: bool = no_cache_option,
    simulate: bool = simulate_option,
    json_: bool = json_option,
) -> None:
    """Queue a search run in the database; print its id.

    Queue a search run in the database and print its id (a coordinator runs it).

    \b
    Example: locoman submit scenario1 --rules paper --wait
    """
    from locoman.coordinator.queue.service import submit_run

    search = search_rules(order, expansion, goal_only_at_limit, rules)
    run_params = params.run_params(scenario, iterations, depth, seed, **search)
    warn(run_params)
    engine = store.open_store(db)
    try:
        run_id = submit_run(engine, run_params, use_cache=not no_cache, simulate=simulate)
    finally:
        engine.dispose()
    if not wait:
        if json_:
            emit_json({"run_id": run_id})
        else:
            typer.echo(run_id)
        return
    typer.echo(f"submitted run {run_id}", err=True)
    p = follow(db, run_id, live=not json_)
    if json_:
        emit_json(p)
    else:
        print_solutions(db, run_id)


@guarded
def run(
    scenario: str = typer.Argument(..., help="Scenario name (scenario1) or path to a .toml."),
    iterations: int = typer.Option(None, help="Iteration budget (default: the scenario's)."),
    seed: int = typer.Option(
        None, help="Seed of the expansion order, 0..2**63-1 (default: scenario's)."
    ),
    depth: int = typer.Option(None, help="Depth limit (default: the scenario's)."),
    rules: str = rules_option,
    order: str = order_option,
    expansion: str = expansion_option,
    goal_only_at_limit: bool = goal_only_option,
    workers: int = typer.Option(None, min=1, help="Worker processes (default: CPU count)."),
    db: str = db_option,
    solver: str = typer.Option(
        "real",
        help="real | instant | sleep:S | replay:TRACE[,speed=X][,seed=S] (the last three "
        "only for tests and benchmarks; replay answers from a trace file of a recorded run, "
        "written by `locoman trace`).",
    ),
    no_cache: bool = no_cache_option,
    simulate: bool = simulate_option,
    time_limit: float = typer.Option(
        None,
        "--time-limit",
        min=1.0,
        help="Stop the search after S seconds of wall time (the run stays resumable).",
    ),
    json_: bool = json_option,
) -> None:
    """Search a scene end to end on this machine.

    Embedded search: local coordinator + workers, submit, progress, summary, stop.

    \b
    Example: locoman run scenario1 --time-limit 600
             locoman run my_scene.toml --rules paper
    """
    from locoman.coordinator.queue.runner import run_embedded
    from locoman.workers.handlers import resolve

    resolve(solver)
    # refuse before touching --db
    search = search_rules(order, expansion, goal_only_at_limit, rules)
    warn(params.run_params(scenario, iterations, depth, seed, **search))

    signal.signal(signal.SIGTERM, interrupt)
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
                on_progress=None if bar is None else bar.show,
                use_cache=not no_cache,
                search=search,
                simulate=simulate,
                time_limit_s=time_limit,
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
        f"wall {summary['elapsed_s']:.1f}s, {summary['workers']} workers, "
        f"{summary['cache_hits']} cache hits"
        + (f", {sim_text(summary)}" if summary["simulate"] else "")
        + f"; rules {rules_text(summary['search_rules'])}"
    )
    print_solutions(db, summary["run_id"])


@guarded
def audit(
    run_id: int = typer.Argument(..., help="The finished run whose pruning is audited."),
    false_negatives: int = typer.Option(
        ...,
        "--false-negatives",
        help="Pruned goal prefixes to solve with the full TO (1..100000; all if fewer).",
    ),
    seed: int = typer.Option(0, help="Seed of the sample of pruned prefixes, 0..2**63-1."),
    workers: int = typer.Option(None, min=1, help="Worker processes (default: CPU count)."),
    db: str = db_option,
    solver: str = typer.Option(
        "real", help="real | instant | sleep:S | replay:TRACE (tests and benchmarks)."
    ),
    json_: bool = json_option,
) -> None:
    """Pruning audit: solve N pruned goal prefixes in full.

    Pruning audit: the full TO of N pruned goal prefixes; verdicts and the FN rate.

    \b
    Example: locoman audit 1 --false-negatives 25
    """
    from locoman.coordinator.owners.audit import describe
    from locoman.coordinator.queue.runner import run_audit
    from locoman.workers.handlers import resolve

    resolve(solver)
    params.check_seed(seed)
    params.check_count("--false-negatives", false_negatives)
    signal.signal(signal.SIGTERM, interrupt)
    try:
        out = run_audit(db, run_id, false_negatives, seed, workers=workers, solver=solver)
    except KeyboardInterrupt:
        typer.echo("interrupted: the audit is stopped; its verdicts so far are kept", err=True)
        raise typer.Exit(130) from None
    if json_:
        emit_json(out)
        return
    for v in out["verdicts"]:
        typer.echo(
            f"  job {v['job_id']:<6} {v['verdict'] or 'pending':<15} {v['status'] or '':<28} "
            f"{v['iterations'] or 0:>4} it {v['solve_time_s'] or 0:7.1f}s  {v['prefix']}"
        )
    typer.echo(describe(out))
