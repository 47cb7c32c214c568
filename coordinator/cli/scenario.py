"""``locoman scenario list|show``: the scenario files and their contact-mode graphs."""

from __future__ import annotations

import typer

from common.clitools import emit_json, guarded
from common.modes import describe
from common.scenario_files import load_scenario, scenario_names

app = typer.Typer(
    help="Inspect scenario files and their contact-mode graphs.", no_args_is_help=True
)


@app.command("list")
@guarded
def list_() -> None:
    """List the scenarios shipped with locoman (or those in $LOCOMAN_SCENARIOS)."""
    for name in scenario_names():
        typer.echo(name)


@app.command()
@guarded
def show(
    scenario: str = typer.Argument(..., help="Scenario name (scenario1) or path to a .toml file."),
    json_: bool = typer.Option(False, "--json", help="Print one JSON object."),
) -> None:
    """Validate a scenario and show its interfaces, mode count and Γ of the initial mode."""
    info = describe(load_scenario(scenario))
    if json_:
        emit_json(info)
        return
    typer.echo(f"{info['name']}: {info['description']}")
    typer.echo(f"  active interfaces:  {', '.join(info['interfaces']['active'])}")
    typer.echo(f"  passive interfaces: {', '.join(info['interfaces']['passive'])}")
    typer.echo(
        f"  modes: {info['modes']}   goal modes: {info['goal_modes']}   "
        f"max_changes: {info['max_changes']}   depth: {info['depth']}"
    )
    typer.echo(f"  initial mode: {info['initial_mode']}")
    typer.echo(f"  successors of the initial mode: {len(info['successors_of_initial'])}")
