"""``locoman dashboard`` (a live, read-only web page over a database) and ``locoman
compare A B`` (two runs side by side, the page's comparison as a table).

Thin faces over ``coordinator.dashboard``; the server's libraries (Starlette, uvicorn:
the ``viz`` extra) are imported only when ``dashboard`` runs.
"""

from __future__ import annotations

import typer

from locoman.common.clitools import emit_json, guarded
from locoman.common.errors import LocomanError
from locoman.coordinator.cli.options import db_option, json_option
from locoman.coordinator.dashboard.compare import RunRef, compare_refs, comparison_table

RUN_HELP = "A run id of --db, or DB:RUN for a run of another database file."


def register(app: typer.Typer) -> None:
    """Add ``dashboard`` and ``compare`` to ``app``."""
    app.command("dashboard")(dashboard)
    app.command("compare")(compare)


def _server():
    try:
        from locoman.coordinator.dashboard import server
    except ImportError as exc:
        raise LocomanError(
            f"locoman dashboard needs its web server ({exc.name} is missing): "
            "pip install -e '.[viz]'"
        ) from None
    return server


@guarded
def dashboard(
    db: str = db_option,
    port: int = typer.Option(8765, "--port", help="Port to listen on (0: a free one)."),
    host: str = typer.Option(
        "127.0.0.1", "--host", help="Address to listen on (default loopback only)."
    ),
    run_id: int = typer.Option(
        None, "--run", metavar="RUN", help="The run shown first (default: the newest)."
    ),
) -> None:
    """Serve a live, read-only web page over the database.

    Serve a live web page over the database, read-only: runs and their rules, the
    discovery curve, the tree per depth, solve times, families, solutions, two runs
    side by side. It never writes the database and never blocks the coordinator.

    \b
    Example: locoman dashboard --db runs.db   (then open http://127.0.0.1:8765/)
    """
    _server().serve(db, host=host, port=port, run_id=run_id)


@guarded
def compare(
    a: str = typer.Argument(..., metavar="A", help=RUN_HELP),
    b: str = typer.Argument(..., metavar="B", help=RUN_HELP),
    db: str = db_option,
    json_: bool = json_option,
) -> None:
    """Compare two runs side by side.

    Two runs side by side: rules, tree counts, TO solves, validated solutions, first
    solution, elapsed time, TO and kin medians, behaviour families.

    \b
    Example: locoman compare 1 2   (or: locoman compare a.db:1 b.db:1)
    """
    result = compare_refs(RunRef.parse(a, db), RunRef.parse(b, db))
    if json_:
        emit_json(result.to_json())
        return
    typer.echo(comparison_table(result))
