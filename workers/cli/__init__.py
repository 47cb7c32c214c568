"""The solver commands (kin, trajopt, validate, worker, compile), mounted on ``locoman``.

Each command module imports its solver lazily, inside the command, so that
``locoman --help`` and the coordinator's own commands never load CasADi.
"""

from __future__ import annotations

import typer


def register(app: typer.Typer) -> None:
    """Add the solver commands to ``app``."""
    from locoman.workers.cli import compile, kin, trajopt, validate, worker

    kin.register(app)
    validate.register(app)
    worker.register(app)
    trajopt.register(app)
    compile.register(app)
