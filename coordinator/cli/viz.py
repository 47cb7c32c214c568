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
    fake = _fake(row) if row is not None else ""
    return traj, str(sid), f"solution #{sid} (run {run_id}){cost}{fake}"


def _fake(row: dict) -> str:
    """The title suffix of a test solver's result (nothing was solved)."""
    return FAKE_TITLE if row["solver"] in FAKE_SOLVERS else ""


def _best(run_id: int, n: int | None, db: str) -> list[tuple[Trajectory, str, str]]:
    """The run's ``n`` best validated solutions with a trajectory (titled by id, family and
    J), or (``n`` None) the best of every behaviour family, titled by the family first."""
    engine = reader(db)
    try:
        with engine.connect() as conn:
            rows = [s for s in reports.list_solutions(conn, run_id) if s["validated"]]
            rows = [s for s in rows if s["has_trajectory"]]  # best J first
            if n is None:
                firsts: dict[str, dict] = {}
                for s in rows:
                    firsts.setdefault(s["family"] or reports.UNLABELLED, s)
                chosen = [
                    (row, f"{name} · #{row['id']} · J {row['cost']:.4g}" + _fake(row))
                    for name, row in firsts.items()
                ]
            else:
                chosen = [
                    (
                        s,
                        f"#{s['id']} · {s['family'] or reports.UNLABELLED} · J {s['cost']:.4g}"
                        + _fake(s),
                    )
                    for s in rows[:n]
                ]
            out = [(reports.solution_trajectory(conn, s["id"]), str(s["id"]), title)
                   for s, title in chosen]  # fmt: skip
    finally:
        engine.dispose()
    if not out:
        raise StoreError(f"run {run_id} has no validated solution with a trajectory")
    return out


def _check_flags(targets: list[str], best, per_family: bool, ghosts: bool, overlay) -> None:
    """One-line errors for the combinations ``show`` refuses."""
    several = "--best" if best is not None else "--best-per-family" if per_family else None
    if best is not None and per_family:
        raise LocomanError("--best N and --best-per-family exclude each other: choose one")
    if several and len(targets) != 1:
        raise LocomanError(f"{several} takes one RUN id, got {len(targets)} arguments")
    if overlay is not None and (several or len(targets) > 1):
        what = several or "several trajectories"
        raise LocomanError(f"--overlay goes with one plan (a solution id or a file), not {what}")
    if ghosts and not several and len(targets) == 1:
        raise LocomanError(
            "--ghosts needs several solutions: --best N, --best-per-family or 2+ targets"
        )


SHOW_SUFFIXES = (".html", ".mp4", ".gif")


def _is_video(out: Path | None) -> bool:
    """Whether ``out`` is a video (.mp4, .gif); a one-line error for another suffix."""
    if out is None:
        return False
    suffix = out.suffix.lower()
    if suffix not in (*SHOW_SUFFIXES, ".htm"):
        raise LocomanError(
            f"{out}: the output must end in {', '.join(SHOW_SUFFIXES[:-1])} or "
            f"{SHOW_SUFFIXES[-1]} (a page or a video)"
        )
    return suffix in (".mp4", ".gif")


@guarded
def show(
    targets: list[str] = typer.Argument(  # noqa: B008
        ...,
        metavar="SOLUTION_ID|FILE.npz|RUN ...",
        help=TARGET_HELP + " A run id with --best or --best-per-family. Several: played "
        "together, the first solid, the others as translucent ghosts.",
    ),
    out: Path = typer.Option(  # noqa: B008
        None,
        "--out",
        "-o",
        help="Output .html, or a video .mp4 or .gif rendered in headless Chromium "
        "(default: solution-ID.html, FILE.html or, with --best, run-RUN-best.html).",
    ),
    best: int = typer.Option(
        None,
        "--best",
        min=1,
        help="The argument is a RUN id: one page with its N best validated solutions.",
    ),
    best_per_family: bool = typer.Option(
        False,
        "--best-per-family",
        help="The argument is a RUN id: one playback per behaviour family (its lowest-J "
        "validated solution), labelled with the family's name.",
    ),
    ghosts: bool = typer.Option(
        False,
        "--ghosts",
        help="With --best or --best-per-family: play the solutions on one timeline, the "
        "first solid, the others translucent (a selector between them otherwise).",
    ),
    overlay: Path = typer.Option(  # noqa: B008
        None,
        "--overlay",
        metavar="SIM.npz",
        help="Also play this simulation of the plan (locoman simulate --out) as a "
        "translucent robot and box on the same clock, with its own mode timeline.",
    ),
    fps: float = typer.Option(25.0, "--fps", min=1.0, max=60.0, help="Video frame rate [1/s]."),
    speed: float = typer.Option(
        1.0, "--speed", min=0.05, max=10.0, help="Video playback speed (0.5: slow motion)."
    ),
    size: str = typer.Option("960x540", "--size", metavar="WxH", help="Video frame size [px]."),
    db: str = db_option,
) -> None:
    """Play a behaviour: an offline HTML page or a video.

    Write one self-contained HTML page that plays the behaviour offline (meshcat), or a
    video of it (--out x.mp4 or x.gif, rendered in headless Chromium).

    \b
    Example: locoman show 7 --overlay sim.npz
             locoman show 1 --best-per-family --out families.mp4
    """
    video = _is_video(out)
    _check_flags(targets, best, best_per_family, ghosts, overlay)
    page = _viewer("page")
    recorder = _viewer("video") if video else None
    frame = recorder.parse_size(size) if recorder is not None else None
    sim = None
    if best is not None or best_per_family:
        run_id = _solution_id(targets[0], "run id")
        items = _best(run_id, best, db)
        kind = "families" if best_per_family else "best"
        default, heading = f"run-{run_id}-{kind}.html", f"locoman run {run_id}"
    else:
        items = [load_target(t, db) for t in targets]
        plan, key, title = items[0]
        stem = f"{'solution-' + key if key.isdigit() else key}"
        default, heading = f"{stem}.html", title
        if overlay is not None:
            sim = Trajectory.load(overlay)
            page.check_overlay(plan, sim, str(overlay))
            heading = f"{title} + simulation {overlay.name}"
            default, items = f"{stem}-overlay.html", [(plan, key, heading)]
        elif len(items) > 1:
            ghosts, default = True, f"{stem}-ghosts.html"
    if ghosts:
        (plan, key, title), rest = items[0], items[1:]
        for traj, _, label in rest:
            page.check_ghost(plan, traj, label)
        extra = tuple(page.Ghost(label, traj) for traj, _, label in rest)
        playbacks = [page.Playback(key, title, plan, ghosts=extra)]
        what = f"{len(items)} trajectories on one timeline"
    else:
        playbacks = [page.Playback(key, title, traj, sim) for traj, key, title in items]
        what = f"{len(playbacks)} trajectories" + (f", {overlay} overlaid" if sim else "")
    path = out or Path(default)
    if recorder is not None:
        n = recorder.write_video(playbacks, path, heading, fps=fps, speed=speed, size=frame)
        typer.echo(f"wrote {path} ({path.stat().st_size / 1e6:.2f} MB, {n} frames, {what})")
        return
    written = page.write_show(playbacks, path, heading=heading)
    typer.echo(f"wrote {path} ({written / 1e6:.2f} MB, {what})")


@guarded
def plot(
    target: str = typer.Argument(..., metavar="SOLUTION_ID|FILE.npz", help=TARGET_HELP),
    out: Path = typer.Option(  # noqa: B008
        None, "--out", "-o", help="Output .png or .svg (default: solution-ID.png, FILE.png)."
    ),
    db: str = db_option,
) -> None:
    """Plot a behaviour's contact forces, box and CoM.

    Plot contact forces (normal, tangential), box height and speed, CoM height, modes.

    \b
    Example: locoman plot 7 --out forces.svg
    """
    if out is not None and out.suffix.lower() in (".mp4", ".gif"):
        raise LocomanError(
            f"{out}: the plot file must end in .png or .svg (a video: locoman show … --out {out})"
        )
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
    """Write an HTML report of a run.

    Write an HTML report of a run: tree per depth, solve times, behaviour families (each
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
