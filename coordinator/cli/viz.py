"""The viewer commands: ``show``, ``plot``, ``report``.

Thin faces: the trajectories and rows come from the coordinator's read side
(``coordinator.reports``) or from a file (``common.trajectory``); the pages and figures
are the ``viewer`` package's, imported lazily (it needs the ``viz`` extra).
"""

from __future__ import annotations

import importlib
from pathlib import Path

import typer

from locoman.common.clitools import guarded
from locoman.common.errors import LocomanError, StoreError
from locoman.common.results import FAKE_SOLVERS, FAKE_TITLE
from locoman.common.trajectory import Trajectory
from locoman.coordinator import reports, store
from locoman.coordinator.cli.options import db_option, reader

TARGET_HELP = "A solution id (see locoman solutions) or a trajectory file (.npz)."


def register(app: typer.Typer) -> None:
    """Add the viewer commands to ``app``."""
    for fn in (show, plot, report):
        app.command(fn.__name__)(fn)


def _viewer(module: str):
    try:
        return importlib.import_module(f"locoman.viewer.{module}")
    except ImportError as exc:
        raise LocomanError(
            f"this command needs the viewer's dependencies ({exc.name} is missing): "
            "pip install -e '.[viz]'"
        ) from None


def _suffix(out: Path | None, allowed: tuple[str, ...], what: str) -> None:
    if out is not None and out.suffix.lower() not in allowed:
        raise LocomanError(f"{out}: the {what} file must end in {' or '.join(allowed)}")


def _solution_id(text: str, what: str = "solution id") -> int:
    try:
        return int(text)
    except ValueError:
        raise LocomanError(f"{text}: not a {what} and not an .npz file") from None


def load_target(target: str, db: str) -> tuple[Trajectory, str, str]:
    """(trajectory, key, title) of a file or a stored solution."""
    path = Path(target)
    if target.endswith(".npz") or path.exists():
        traj = Trajectory.load(path)
        return traj, path.stem, f"{path.name} · {traj.scenario_obj().name}"
    sid = _solution_id(target)
    engine = reader(db)
    try:
        with engine.connect() as conn:
            traj = reports.solution_trajectory(conn, sid)
            run_id = store.get_solution(conn, sid)["run_id"]
            row = next((s for s in reports.list_solutions(conn, run_id) if s["id"] == sid), None)
    finally:
        engine.dispose()
    cost = f" · J {row['cost']:.4g}" if row is not None else ""
    fake = FAKE_TITLE if row is not None and row["solver"] in FAKE_SOLVERS else ""
    return traj, str(sid), f"solution #{sid} (run {run_id}){cost}{fake}"


def _best(run_id: int, n: int, db: str) -> list[tuple[Trajectory, str, str]]:
    engine = reader(db)
    try:
        with engine.connect() as conn:
            rows = [s for s in reports.list_solutions(conn, run_id) if s["validated"]]
            rows = [s for s in rows if s["has_trajectory"]][:n]
            out = [
                (reports.solution_trajectory(conn, s["id"]), str(s["id"]),
                 f"#{s['id']} · J {s['cost']:.4g}"
                 + (FAKE_TITLE if s["solver"] in FAKE_SOLVERS else ""))
                for s in rows
            ]  # fmt: skip
    finally:
        engine.dispose()
    if not out:
        raise StoreError(f"run {run_id} has no validated solution with a trajectory")
    return out


@guarded
def show(
    target: str = typer.Argument(
        ..., metavar="SOLUTION_ID|FILE.npz|RUN", help=TARGET_HELP + " A run id with --best."
    ),
    out: Path = typer.Option(  # noqa: B008
        None,
        "--out",
        "-o",
        help="Output .html (default: solution-ID.html, FILE.html or, with --best, "
        "run-RUN-best.html).",
    ),
    best: int = typer.Option(
        None,
        "--best",
        min=1,
        help="The argument is a RUN id: one page with its N best validated solutions.",
    ),
    overlay: Path = typer.Option(  # noqa: B008
        None,
        "--overlay",
        metavar="SIM.npz",
        help="Also play this simulation of the plan (locoman simulate --out) as a "
        "translucent robot and box on the same clock, with its own mode timeline.",
    ),
    db: str = db_option,
) -> None:
    """Write one self-contained HTML page that plays the behaviour offline (meshcat).

    \b
    Example: locoman show 7 --overlay sim.npz   (or: locoman show 1 --best 3)
    """
    _suffix(out, (".html",), "playback")
    if overlay is not None and best is not None:
        raise LocomanError("--overlay goes with one plan (a solution id or a file), not --best")
    page = _viewer("page")
    sim = None
    if best is not None:
        run_id = _solution_id(target, "run id")
        items = _best(run_id, best, db)
        default, heading = f"run-{run_id}-best.html", f"locoman run {run_id}"
    else:
        items = [load_target(target, db)]
        plan, key, title = items[0]
        stem = f"{'solution-' + key if key.isdigit() else key}"
        default, heading = f"{stem}.html", title
        if overlay is not None:
            sim = Trajectory.load(overlay)
            page.check_overlay(plan, sim, str(overlay))
            heading = f"{title} + simulation {overlay.name}"
            default, items = f"{stem}-overlay.html", [(plan, key, heading)]
    playbacks = [page.Playback(key, title, traj, sim) for traj, key, title in items]
    path = out or Path(default)
    size = page.write_show(playbacks, path, heading=heading)
    what = f"{len(playbacks)} trajectories" + (f", {overlay} overlaid" if sim is not None else "")
    typer.echo(f"wrote {path} ({size / 1e6:.2f} MB, {what})")


@guarded
def plot(
    target: str = typer.Argument(..., metavar="SOLUTION_ID|FILE.npz", help=TARGET_HELP),
    out: Path = typer.Option(  # noqa: B008
        None, "--out", "-o", help="Output .png or .svg (default: solution-ID.png, FILE.png)."
    ),
    db: str = db_option,
) -> None:
    """Plot contact forces (normal, tangential), box height and speed, CoM height, modes.

    \b
    Example: locoman plot 7 --out forces.svg
    """
    _suffix(out, (".png", ".svg"), "plot")
    plotting = _viewer("plot")
    traj, key, title = load_target(target, db)
    path = out or Path(f"{'solution-' + key if key.isdigit() else key}.png")
    size = plotting.write_plot(traj, path, title)
    typer.echo(f"wrote {path} ({size / 1e3:.0f} kB)")


@guarded
def report(
    run_id: int = typer.Argument(..., metavar="RUN", help="Run id."),
    out: Path = typer.Option(None, "--out", "-o", help="Output directory (default report-RUN)."),  # noqa: B008
    best: int = typer.Option(
        5, "--best", min=0, help="Playbacks and plots for the N best validated solutions."
    ),
    db: str = db_option,
) -> None:
    """Write an HTML report of a run: tree per depth, solve times, behaviour families (each
    with its best solution's playback), ranked solutions.

    \b
    Example: locoman report 1 --best 5
    """
    writer = _viewer("report")
    engine = reader(db)
    try:
        with engine.connect() as conn:
            rows = reports.run_report(conn, run_id)
            chosen = [s for s in rows["solutions"] if s["validated"] and s["has_trajectory"]]
            ids = [s["id"] for s in chosen[:best]]  # and the best of every family
            playable = {s["id"] for s in chosen}
            ids += [f["best"] for f in rows["families"] if f["best"] in playable]
            trajectories = {i: reports.solution_trajectory(conn, i) for i in dict.fromkeys(ids)}
    finally:
        engine.dispose()
    directory = out or Path(f"report-{run_id}")
    files = writer.write_report(rows, trajectories, directory)
    typer.echo(
        f"wrote {directory}/ ({len(files)} files: index.html, {len(trajectories)} playbacks)"
    )
