"""``locoman scenario list|check|show``: the scenario files, the door checks, the graphs."""

from __future__ import annotations

import typer

from locoman.common.clitools import emit_json, guarded
from locoman.common.modes import describe
from locoman.common.scenario import scene_summary
from locoman.common.scenario_files import load_scenario, scenario_descriptions

app = typer.Typer(
    help="Inspect scenario files and check them at the door.",
    no_args_is_help=True,
    rich_markup_mode=None,
)


@app.command("list")
@guarded
def list_(json_: bool = typer.Option(False, "--json", help="Print one JSON object.")) -> None:
    """List the shipped scenarios.

    List the scenarios shipped with locoman (or those in $LOCOMAN_SCENARIOS), each with
    its one-line description.

    \b
    Example: locoman scenario list
    """
    scenes = scenario_descriptions()
    if json_:
        emit_json(scenes)
        return
    width = max(map(len, scenes), default=0)
    for name, description in scenes.items():
        typer.echo(f"{name:<{width}}  {description}")


@app.command()
@guarded
def check(
    scenario: str = typer.Argument(..., help="Scenario name (scenario1) or path to a .toml file."),
    json_: bool = typer.Option(False, "--json", help="Print one JSON object."),
) -> None:
    """Check a scene at the door.

    Check a scene at the door: x_init clear of every collision margin, its contacts
    holding, the goal region on the tabletop, palm patches that fit, the table off the
    robot's footprint; warn when a lift cannot reach the goal. One line per finding;
    exit 0 when it passes (warnings allowed), 2 when refused.

    \b
    Example: locoman scenario check my_scene.toml
    """
    from locoman.common import door  # pinocchio and coal: only for the commands that need them

    report = door.inspect(load_scenario(scenario))
    if json_:
        emit_json(
            {
                "source": report.source,
                "ok": report.ok,
                "errors": [vars(f) for f in report.errors],
                "warnings": [vars(f) for f in report.warnings],
                "reach_m": report.reach,
            }
        )
    else:
        for line in report.lines():
            typer.echo(line, err=True)
        if report.ok:
            typer.echo(f"{report.source}: passes the door ({len(report.warnings)} warnings)")
    raise typer.Exit(0 if report.ok else 2)


@app.command()
@guarded
def show(
    scenario: str = typer.Argument(..., help="Scenario name (scenario1) or path to a .toml file."),
    json_: bool = typer.Option(False, "--json", help="Print one JSON object."),
) -> None:
    """Show a scene: box, table, goal, interfaces, modes.

    Validate a scenario (file and door checks) and show the box (size, mass), the table
    height, the goal region, the interfaces, the mode count and Γ of the initial mode.

    \b
    Example: locoman scenario show scenario2
    """
    from locoman.common import door

    sc = load_scenario(scenario)
    report = door.check_scenario(sc)
    info = {**describe(sc), **scene_summary(sc)}
    if json_:
        emit_json({**info, "warnings": [f.message for f in report.warnings]})
        return
    for line in report.lines():
        typer.echo(line, err=True)
    typer.echo(f"{info['name']}: {info['description']}")
    for line in scene_lines(info):
        typer.echo(f"  {line}")
    typer.echo(f"  active interfaces:  {', '.join(info['interfaces']['active'])}")
    typer.echo(f"  passive interfaces: {', '.join(info['interfaces']['passive'])}")
    typer.echo(
        f"  modes: {info['modes']}   goal modes: {info['goal_modes']}   "
        f"max_changes: {info['max_changes']}   depth: {info['depth']}"
    )
    typer.echo(f"  initial mode: {info['initial_mode']}")
    typer.echo(f"  successors of the initial mode: {len(info['successors_of_initial'])}")


def _m(values: list[float]) -> str:
    return " × ".join(f"{v:g}" for v in values)


def scene_lines(info: dict) -> list[str]:
    """``scene_summary``'s figures in three lines: box, table, goal region."""
    box, table, goal = info["box"], info["table"], info["goal"]
    x, y, z = box["initial_position_m"]
    cx, cy = table["center_xy_m"]
    out = [
        f"box:   {_m(box['size_m'])} m, {box['mass_kg']:g} kg, centre at ({x:g}, {y:g}, {z:g}) m",
        f"table: top at {table['top_m']:g} m, {_m(table['footprint_m'])} m centred at "
        f"({cx:g}, {cy:g}) m",
    ]
    if goal is None:
        return [*out, "goal:  none"]
    (x0, x1), (y0, y1) = goal["region_x_m"], goal["region_y_m"]
    return [
        *out,
        f"goal:  {goal['interface']} on {goal['partner']}, box centre in x [{x0:g}, {x1:g}] m, "
        f"y [{y0:g}, {y1:g}] m",
    ]
