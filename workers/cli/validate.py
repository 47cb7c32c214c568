"""``locoman validate FILE.npz [--json]``: the independent check of a trajectory file.

Exit codes: 0 valid, 1 invalid (a check failed), 2 unreadable (missing or corrupt
file, off-contract fields, bad embedded scenario).
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from locoman.common.clitools import emit_json, guarded

INVALID_EXIT = 1


def register(app: typer.Typer) -> None:
    """Add ``validate`` to ``app``."""
    app.command("validate")(validate)


@guarded
def validate(
    file: Annotated[Path, typer.Argument(help="Trajectory file (.npz, see docs/trajectory.md).")],
    json_out: bool = typer.Option(False, "--json", help="Print the report as JSON."),
) -> None:
    """Check a trajectory file against physics and its scene.

    Check a trajectory against physics and its scenario (docs/trajectory.md).

    \b
    Example: locoman validate plan.npz
    """
    from locoman.common.trajectory import Trajectory
    from locoman.workers.validate import validate as run

    report = run(Trajectory.load(file))
    if json_out:
        emit_json({"file": str(file), **report.to_dict()})
    else:
        width = max(len(k) for k in report.residuals)
        for name, value in report.residuals.items():
            typer.echo(f"{name:<{width}}  {value:11.4g}  (tol {report.tolerances[name]:.3g})")
        for line in report.failures:
            typer.echo(f"FAIL {line}")
        typer.echo(f"{file}: {'valid' if report.valid else 'INVALID'}")
    if not report.valid:
        raise typer.Exit(INVALID_EXIT)
