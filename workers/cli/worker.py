"""``locoman worker``: start N stateless worker processes connected to a coordinator."""

from __future__ import annotations

import typer

from common.clitools import guarded
from common.errors import TransportError
from common.transport import DEFAULT_CLUSTER, DEFAULT_ENDPOINT, WORKER_KINDS, check_endpoint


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
        help="real (default) | instant | sleep:SECONDS; the "
        "last two exist only for tests and benchmarks.",
    ),
) -> None:
    """Run workers in the foreground (spawned processes; Ctrl-C stops them all)."""
    import signal
    import threading

    from workers import handlers
    from workers.service import Pool, WorkerConfig, serve

    if kind not in WORKER_KINDS:
        raise TransportError(f"--kind {kind!r}: valid kinds are {', '.join(WORKER_KINDS)}")
    check_endpoint(connect)
    handlers.resolve(solver)
    config = WorkerConfig(connect=connect, cluster=cluster, kind=kind, solver=solver)
    if count == 1:  # in this process: its pid is the worker's (handy for kill tests)
        stop = threading.Event()
        signal.signal(signal.SIGTERM, lambda *_: stop.set())
        try:
            serve(config, stop)
        except KeyboardInterrupt:
            pass
        return

    def _interrupt(_signum: int, _frame: object) -> None:
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, _interrupt)
    pool = Pool(config, count).start()
    typer.echo(f"worker: {pool.count} {kind} workers ({solver}) connected to {connect}", err=True)
    try:
        for p in pool.processes:
            p.join()
    except KeyboardInterrupt:
        pass
    finally:
        pool.stop()
