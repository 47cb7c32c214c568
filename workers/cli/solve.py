"""``locoman kin``: solve problem (8) for one sequence (trajopt and validate join here)."""

from __future__ import annotations

import typer


def register(app: typer.Typer) -> None:
    """Add the solver commands to ``app``."""
