"""The Typer app ``locoman``: thin commands over library functions.

Sub-apps and commands register here; the solver commands come from ``workers.cli``
(the only place the coordinator package touches a solver module, and lazily).
"""

from __future__ import annotations

import sys

import typer

from locoman.coordinator.cli import (
    dashboard,
    export,
    reading,
    scenario,
    search,
    simulate,
    trace,
    viz,
)
from locoman.workers.cli import register as register_worker_commands

app = typer.Typer(
    name="locoman",
    help="Discover loco-manipulation behaviours by MCTS over contact-mode sequences.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # plain click help: wraps at any width, no markup eats [search]
)
app.add_typer(scenario.app, name="scenario")
register_worker_commands(app)
search.register(app)
reading.register(app)
export.register(app)
viz.register(app)
simulate.register(app)
dashboard.register(app)
trace.register(app)


def main() -> None:
    """The ``locoman`` console script: the app, with usage errors in one line too."""
    # click's UsageError, whether typer vendors click or depends on it
    usage_error = next(c for c in typer.BadParameter.__mro__ if c.__name__ == "UsageError")
    try:
        code = app(standalone_mode=False)
    except usage_error as exc:
        ctx = getattr(exc, "ctx", None)
        if type(exc).__name__ == "NoArgsIsHelpError":  # the help is printed already
            sys.exit(2)
        where = f" (see {ctx.command_path} --help)" if ctx else ""
        typer.echo(f"error: {exc.format_message()}{where}", err=True)
        sys.exit(2)
    except typer.Abort:
        typer.echo("aborted", err=True)
        sys.exit(130)
    sys.exit(code if isinstance(code, int) else 0)
