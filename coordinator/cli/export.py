"""``locoman export SOLUTION|FILE OUT``: a solution as the trajectory file, or dense.

Without ``--rate`` an ``.npz`` OUT is the knot file of the trajectory contract
(``common.trajectory``); with ``--rate HZ`` (or a ``.csv`` OUT) it is the dense file of
``common.dense``: the plan resampled by the transcription's rule, with joint torques and
contact wrenches (docs/trajectory.md, "The dense file"). ``common.dense`` needs pinocchio
and is imported when a dense file is written, so the CLI starts without it.
"""

from __future__ import annotations

import math
from pathlib import Path

import typer

from locoman.common.clitools import emit_json, guarded
from locoman.common.errors import LocomanError
from locoman.coordinator.cli.options import db_option, json_option
from locoman.coordinator.cli.viz import TARGET_HELP, load_target

#: The output kinds, by file suffix.
SUFFIXES = (".npz", ".csv")


def register(app: typer.Typer) -> None:
    """Add ``export`` to ``app``."""
    app.command("export")(export)


@guarded
def export(
    target: str = typer.Argument(..., metavar="SOLUTION_ID|FILE.npz", help=TARGET_HELP),
    file: str = typer.Argument(
        ...,
        metavar="OUT",
        help="Output file: .npz (without --rate: the trajectory contract's knot file) "
        "or .csv (one row per sample, a header of column names).",
    ),
    rate: float = typer.Option(
        None,
        "--rate",
        help="Resample at this rate in Hz (t_0 + s/HZ, and t_N), with joint torques "
        "and contact wrenches. Without it a .csv holds one row per knot.",
    ),
    db: str = db_option,
    json_: bool = json_option,
) -> None:
    """Write a solution's trajectory: knots, or dense.

    Write a solution's trajectory: the knot file (.npz), or dense at --rate HZ.

    \b
    Example: locoman export 7 best-500hz.csv --rate 500
    """
    suffix = Path(file).suffix.lower()
    if suffix not in SUFFIXES:
        raise LocomanError(f"{file}: the export file must end in one of {', '.join(SUFFIXES)}")
    if rate is not None and not (math.isfinite(rate) and rate > 0):
        raise LocomanError(f"--rate {rate:g}: must be a positive number of Hz")
    if not Path(file).resolve().parent.is_dir():
        raise LocomanError(f"{file}: directory {Path(file).parent} does not exist")
    traj, key, _ = load_target(target, db)
    if rate is None and suffix == ".npz":
        traj.save(file)  # the contract was checked on the way out of the database
        keys = sorted(traj.to_arrays())
        summary = {"target": key, "file": file, "samples": len(traj.t), "rate_hz": None}
    else:
        from locoman.common.dense import export_dense

        dense = export_dense(traj, file, rate)
        keys = sorted(dense.to_arrays()) if suffix == ".npz" else dense.columns()[0]
        summary = {"target": key, "file": file, "samples": len(dense.t), "rate_hz": rate}
    if json_:
        emit_json({**summary, "duration_s": float(traj.t[-1] - traj.t[0]), "keys": list(keys)})
    elif rate is None and suffix == ".npz":
        typer.echo(f"wrote {file} ({', '.join(keys)})")
    else:
        where = "the knots" if rate is None else f"{rate:g} Hz"
        what = f"{len(keys)} columns" if suffix == ".csv" else ", ".join(keys)
        typer.echo(f"wrote {file} ({summary['samples']} samples at {where}; {what})")
