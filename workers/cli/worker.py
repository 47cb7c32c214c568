"""``locoman worker``: start N stateless worker processes connected to a coordinator."""

from __future__ import annotations

import typer

from locoman.common.clitools import guarded
from locoman.common.errors import ConnectError, ParameterError, TransportError
from locoman.common.transport import DEFAULT_CLUSTER, DEFAULT_ENDPOINT, WORKER_KINDS, Keys
from locoman.common.zenoh_config import check_endpoint_config

MAX_CONNECT_TIMEOUT_S = 7 * 24 * 3600.0


def register(app: typer.Typer) -> None:
    """Add ``worker`` to ``app``."""
    app.command("worker")(worker)


@guarded
def worker(
    kind: str = typer.Option("any", help="Jobs to take: kin (problem 8), to (problem 10), any."),
    count: int = typer.Option(None, min=1, help="Worker processes (default: CPU count)."),
    connect: str = typer.Option(DEFAULT_ENDPOINT, help="Zenoh endpoint of the coordinator."),
    cluster: str = typer.Option(DEFAULT_CLUSTER, help="Cluster name: keys locoman/<cluster>/…"),
    solver: str = typer.Option(
        "real",
        help="real (default) | instant | sleep:SECONDS | replay:TRACE[,speed=X][,seed=S]; "
        "the last three exist only for tests and benchmarks (replay answers every job from "
        "the trace file TRACE of a recorded run, written by `locoman trace`, sleeping its "
        "solve time / X).",
    ),
    sessions: int = typer.Option(
        1,
        min=1,
        help="Workers per process, one thread each (own id and Zenoh session); above 1 "
        "only with a test solver (many sleeping workers without a process each).",
    ),
    zenoh_config: str = typer.Option(
        None,
        help="Zenoh's own JSON5 config (TLS root CA, user/password); mode, endpoint and "
        "scouting stay ours. See deploy/README.md.",
    ),
    connect_timeout: float = typer.Option(
        60.0,
        help="Keep retrying to reach the coordinator for this long [s] (backoff 0.5 s "
        "doubling to 8 s), then exit non-zero.",
    ),
) -> None:
    """Run solver workers in the foreground.

    Run workers in the foreground (spawned processes; Ctrl-C stops them all).

    A worker that dies is respawned (at most 5 times a minute per process).

    \b
    Example: locoman worker --count 2 --connect tcp/127.0.0.1:7447
             locoman worker --sessions 32 --solver replay:run.trace,speed=30
    """
    import logging
    import signal
    import threading

    from locoman.workers import handlers
    from locoman.workers.pool import Pool
    from locoman.workers.service import WorkerConfig, check_sessions, serve_sessions

    if kind not in WORKER_KINDS:
        raise TransportError(f"--kind {kind!r}: valid kinds are {', '.join(WORKER_KINDS)}")
    if not 0 <= connect_timeout <= MAX_CONNECT_TIMEOUT_S:
        raise ParameterError(
            f"--connect-timeout must be in 0..{MAX_CONNECT_TIMEOUT_S:g} s, got {connect_timeout}"
        )
    check_endpoint_config(connect, "connect", zenoh_config)
    Keys(cluster)
    handlers.resolve(solver)
    check_sessions(solver, sessions)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s: %(message)s")
    config = WorkerConfig(
        connect=connect,
        cluster=cluster,
        kind=kind,
        solver=solver,
        zenoh_config=zenoh_config,
        connect_timeout_s=connect_timeout,
        sessions=sessions,
    )
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    if count == 1:  # in this process: its pid is the worker's (handy for kill tests)
        try:
            serve_sessions(config, stop)
        except KeyboardInterrupt:
            pass
        return
    pool = Pool(config, count).start()
    typer.echo(
        f"worker: started {pool.count * sessions} {kind} workers ({pool.count} processes, "
        f"{solver}); they connect to {connect}",
        err=True,
    )
    try:
        ended = pool.serve(stop)
    except KeyboardInterrupt:
        ended = "stopped"
    finally:
        pool.stop()
    if ended == "gave up":
        raise ConnectError(f"the workers gave up connecting to {connect}; see their messages")
    if ended != "stopped":
        raise ConnectError("every worker process ended; see their messages above")
