"""``locoman trace [RUN] OUT.trace``: a recorded search's answers as a trace file.

The file is what the ``replay`` test solver answers from (``--solver replay:OUT.trace``,
docs/scaling.md); the database is opened read-only (``coordinator.trace``).
"""

from __future__ import annotations

import typer

from locoman.common.clitools import emit_json, guarded
from locoman.common.errors import LocomanError
from locoman.coordinator.cli.options import db_option, json_option
from locoman.coordinator.trace import write_trace


def register(app: typer.Typer) -> None:
    """Add ``trace`` to ``app``."""
    app.command("trace")(trace)


@guarded
def trace(
    args: list[str] = typer.Argument(  # noqa: B008
        ...,
        metavar="[RUN] OUT.trace",
        help="A run id (omitted: every run), then the trace file to write.",
        show_default=False,
    ),
    db: str = db_option,
    json_: bool = json_option,
) -> None:
    """Write a database's recorded answers as a replay trace file.

    Write the kinematic and TO answers recorded in the database (one run, or every run:
    the first recorded answer of a prefix wins) as a trace file: what the replay test
    solver answers from (locoman worker --solver replay:OUT.trace). Read-only.

    \b
    Example: locoman trace 3 scenario2.trace --db t2.db
    """
    if len(args) > 2:
        raise LocomanError(f"expected [RUN] OUT.trace, got {len(args)} arguments")
    run_id = None
    if len(args) == 2:
        try:
            run_id = int(args[0])
        except ValueError:
            raise LocomanError(f"RUN {args[0]!r}: expected a run id (an integer)") from None
    out = args[-1]
    summary = write_trace(db, out, run_id)
    if json_:
        emit_json(summary.to_dict())
    else:
        typer.echo(
            f"wrote {summary.file}: {summary.kin} kin answers, {summary.to} TO answers "
            f"({summary.bytes} bytes) from {summary.source}"
        )
