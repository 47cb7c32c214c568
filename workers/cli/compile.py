"""``locoman compile``: warm the compiled kinematic NLP cache in the foreground."""

from __future__ import annotations

import sys

import typer

from locoman.common.clitools import emit_json, guarded


def register(app: typer.Typer) -> None:
    """Add ``compile`` to ``app``."""
    app.command("compile")(compile_)


@guarded
def compile_(
    scenarios: list[str] = typer.Argument(  # noqa: B008
        None, help="Scenario names or .toml paths (default: every shipped scenario)."
    ),
    depth: int = typer.Option(
        None,
        "--depth",
        min=0,
        help="Compile depths 1..N (default: LOCOMAN_KIN_COMPILE, i.e. 1).",
    ),
    json_: bool = typer.Option(False, "--json", help="Print one JSON object."),
) -> None:
    """Compile the missing kinematic NLP cache entries now.

    Compile every missing kinematic NLP cache entry now, with a progress bar.

    Exit 0 when every entry exists (cached or compiled now), 1 if a compile failed.
    Takes a few seconds when the cache is warm; gcc needs ~3 min and ~3.3 GB per
    missing depth-1 entry. Solvers otherwise compile in the background on first use.

    \b
    Example: locoman compile scenario1
    """
    from locoman.common.door import load_checked
    from locoman.common.scenario_files import scenario_names
    from locoman.workers.kinematic.compiled import compiled_depths
    from locoman.workers.kinematic.warm import entries, warm_all

    names = scenarios or scenario_names()
    loaded = {name: load_checked(name) for name in names}
    top = compiled_depths() if depth is None else depth
    todo = entries(loaded, top)
    if json_ or not sys.stderr.isatty():
        results = warm_all(todo)
    else:
        results = _with_bar(todo, warm_all)
    failed = [r for r in results if r.state == "failed"]
    if json_:
        emit_json({"entries": [r.to_dict() for r in results], "ok": not failed})
    else:
        for r in results:
            why = f": {r.error}" if r.error else ""
            typer.echo(f"{r.entry} (depth {r.depth}) {r.state} in {r.seconds:.1f} s{why}")
        if not results:
            typer.echo("nothing to compile (depth 0)")
    raise typer.Exit(1 if failed else 0)


def _with_bar(todo, warm_all):
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        SpinnerColumn,
        TextColumn,
        TimeElapsedColumn,
    )

    with Progress(
        SpinnerColumn(),
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=Console(stderr=True),
        transient=True,
    ) as bar:
        task = bar.add_task("kinematic cache", total=len(todo))

        def phase(i: int, text: str) -> None:
            name = todo[i][0].folder.name
            done = text in ("cached", "compiled", "failed")
            bar.update(task, description=f"{name}: {text}", advance=1 if done else 0)

        return warm_all(todo, phase)
