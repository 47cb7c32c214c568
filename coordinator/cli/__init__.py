"""The Typer app ``locoman``: thin commands over library functions.

Sub-apps and commands register here; the solver commands come from ``workers.cli``
(the only place the coordinator package touches a solver module, and lazily).
"""

from __future__ import annotations

import typer

from coordinator.cli import scenario, search, viz
from workers.cli import register as register_worker_commands

app = typer.Typer(
    name="locoman",
    help="Discover loco-manipulation behaviours by MCTS over contact-mode sequences.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
app.add_typer(scenario.app, name="scenario")
register_worker_commands(app)
search.register(app)
viz.register(app)
