"""``locoman simulate SOLUTION|FILE``: roll a planned motion out in MuJoCo and judge it.

A thin face over ``workers.simulate`` (imported lazily: it needs ``mujoco``). Exit codes:
0 executed, 1 the rollout failed a criterion, 2 unreadable input (a bad file or id).
"""

from __future__ import annotations

from pathlib import Path

import typer

from locoman.common.clitools import emit_json, guarded
from locoman.common.errors import LocomanError
from locoman.coordinator.cli.options import db_arg, db_option
from locoman.coordinator.cli.viz import TARGET_HELP, load_target

FAILED_EXIT = 1


def register(app: typer.Typer) -> None:
    """Add ``simulate`` to ``app``."""
    app.command("simulate")(simulate)


def _engine():
    try:
        from locoman.workers.simulate import simulate as run
    except ImportError as exc:
        raise LocomanError(
            f"locoman simulate needs MuJoCo ({exc.name} is missing): pip install mujoco"
        ) from None
    return run


@guarded
def simulate(
    target: str = typer.Argument(..., metavar="SOLUTION_ID|FILE.npz", help=TARGET_HELP),
    out: Path = typer.Option(  # noqa: B008
        None, "--out", "-o", help="Write the simulated motion as a trajectory file (.npz)."
    ),
    settle: float = typer.Option(
        1.0, "--settle", min=0.0, help="How long the final pose is held after the plan [s]."
    ),
    mjcf: Path = typer.Option(  # noqa: B008
        None, "--mjcf", help="Also write the scene's MuJoCo model (MJCF) to this file."
    ),
    controller: str = typer.Option(
        "pd",
        "--controller",
        help="pd: the plan's torques + joint PD (default); wbc: the experimental "
        "whole-body QP (proxsuite) with base feedback.",
    ),
    json_out: bool = typer.Option(False, "--json", help="Print the verdict as JSON."),
    db: str = db_option,
) -> None:
    """Roll a plan out in MuJoCo and judge it.

    Track a planned motion in MuJoCo (1 kHz, feedforward + PD) and judge it.

    \b
    Example: locoman simulate 7 --db s1.db --out sim-7.npz
    """
    if out is not None and out.suffix.lower() != ".npz":
        raise LocomanError(f"{out}: the simulated trajectory file must end in .npz")
    if controller not in ("pd", "wbc"):
        raise LocomanError(f"unknown --controller {controller!r}; valid: pd, wbc")
    run = _engine()
    traj, key, title = load_target(target, db)
    sim = run(traj, settle=settle, controller=controller)
    if out is not None:
        sim.trajectory.save(out)
    if mjcf is not None:
        from locoman.workers.simulate.rollout import scene_model

        mjcf.write_text(scene_model(traj.scenario).xml)
    v = sim.verdict
    if json_out:
        emit_json({"target": key, **v.to_dict(), "wall_time_s": sim.wall_time_s})
    else:
        typer.echo(f"{title}: rolled out in MuJoCo in {sim.wall_time_s:.2f} s wall")
        for name, held in v.held.items():
            began = v.began[name]
            when = "" if held else f"  (from t = {began:.3f} s)"
            typer.echo(f"  {'ok  ' if held else 'FAIL'} {name}{when}")
        for name, value in vars(v.figures).items():
            typer.echo(f"  {name:<24} {value:10.4g}")
        verdict = "executed" if v.executed else f"failed: {v.first_failure}"
        typer.echo(f"{key}: {verdict}")
        if out is not None:
            typer.echo(f"wrote {out} (locoman show {target} --overlay {out}{db_arg(db)})")
    if not v.executed:
        raise typer.Exit(FAILED_EXIT)
