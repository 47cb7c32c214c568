"""``locoman kin``: solve problem (8) for one contact-mode sequence."""

from __future__ import annotations

import typer

from locoman.common.clitools import emit_json, guarded


def register(app: typer.Typer) -> None:
    """Add ``kin`` to ``app``."""
    app.command("kin")(kin)


@guarded
def kin(
    scenario: str = typer.Argument(..., help="Scenario name (scenario1) or path to a .toml file."),
    sequence: str = typer.Option(
        ..., "--sequence", "-s", help="Modes c_0;c_1;...;c_d in text form, starting at c_init."
    ),
    json_: bool = typer.Option(False, "--json", help="Print one JSON object."),
) -> None:
    """Check a prefix's kinematic feasibility, problem (8).

    Check a prefix's kinematic feasibility (eq. 8, 9a, 9b) and print J_kin (eq. 14).

    \b
    Example: locoman kin scenario1 -s "$SEQ"
    (SEQ: modes c_0;c_1;... in text form, e.g. a node's prefix from
    locoman query "SELECT prefix FROM nodes WHERE id = 5")
    """
    from locoman.common.door import load_checked
    from locoman.common.modes import Prefix
    from locoman.workers.kinematic import solve_prefix

    sc = load_checked(scenario)
    result = solve_prefix(sc, Prefix.parse(sequence, sc))
    if json_:
        emit_json(result.to_dict())
    else:
        verdict = "feasible" if result.feasible else f"infeasible ({result.reason})"
        typer.echo(
            f"{verdict}: J_kin {result.j_kin:.4f}, {result.iterations} iterations, "
            f"{result.solve_time_s:.3f} s, max violation {result.max_violation:.2e}"
        )
    raise typer.Exit(0)
