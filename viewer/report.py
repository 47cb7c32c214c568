"""``locoman report``: an HTML report of one run, from plain rows (no database here).

``write_report(report, trajectories, out_dir)`` takes what the coordinator's read side
returns (``coordinator.reports.run_report``) and the trajectories of the solutions to
play, and writes into ``out_dir``: ``index.html`` (run summary, tree size per depth,
solve-time histograms inline as SVG, the solutions ranked by J), ``playback.html``
(one ``locoman show`` page holding every played solution, selected by
``#solution=ID``) and ``plot-<ID>.png`` per played solution. Every link of the index
points at one of these files.
"""

from __future__ import annotations

import html
import io
import os
from pathlib import Path

import numpy as np

from locoman.common.errors import LocomanError
from locoman.common.modes import sequence_label as mode_labels
from locoman.common.results import FAKE_SOLVERS, FAKE_TITLE, fake_banner
from locoman.common.scenario_files import parse_scenario
from locoman.common.search_rules import rules_summary
from locoman.common.trajectory import Trajectory
from locoman.viewer.page import Playback, write_show
from locoman.viewer.plot import write_plot

PLAYBACK = "playback.html"


def plot_name(solution_id: int) -> str:
    return f"plot-{solution_id}.png"


def sequence_label(modes: list[str], scenario_text: str) -> str:
    """``c1 left_hand→box_left · c2 box_bottom→free · …`` (``common.modes.sequence_label``;
    the raw text if it does not parse)."""
    try:
        sc = parse_scenario(scenario_text, source="<run scenario>")
    except LocomanError:
        sc = None
    return mode_labels(modes, sc)


def histogram_svg(values: list[float], title: str) -> str:
    """An inline SVG histogram of solve times [s] (a note when there are none)."""
    if not values:
        return f"<p>{html.escape(title)}: no finished jobs.</p>"
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5, 2.6), layout="constrained")
    ax = fig.subplots()
    ax.hist(values, bins=min(30, max(5, len(values) // 3)), color="#4363d8")
    v = np.asarray(values)
    ax.set_title(
        f"{title}: {len(v)} jobs, median {np.median(v):.3g} s, total {v.sum():.1f} s",
        fontsize="small",
    )
    ax.set_xlabel("solver time [s]")
    ax.set_ylabel("jobs")
    buf = io.StringIO()
    fig.savefig(buf, format="svg")
    text = buf.getvalue()
    return text[text.index("<svg") :]


def _table(headers: list[str], rows: list[list[str]]) -> str:
    head = "".join(f"<th>{h}</th>" for h in headers)
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _num(x, fmt: str = ".4g") -> str:
    return "–" if x is None else format(x, fmt)


def render_index(report: dict, played: set[int]) -> str:
    """The report page; ``played`` are the solution ids with a playback and a plot."""
    p = report["progress"]
    esc = html.escape
    banner = fake_banner(p.get("solvers", ()))
    summary = (
        (f'<p class="fake">{esc(banner)}</p>' if banner else "")
        + f"<p>scenario <b>{esc(p['scenario'])}</b> · status <b>{esc(p['status'])}</b> "
        f"({esc(p['reason'] or '')}) · iterations {p['iterations']}/{p['budget']} · depth "
        f"{p['depth']} · seed {p['seed']} · elapsed {p['elapsed_s']:.1f} s</p>"
        f"<p>search rules {esc(rules_summary(p.get('search_rules')))}</p>"
        f"<p>nodes: {p['feasible']} feasible, {p['pruned']} pruned · kin jobs "
        f"{p['kin_time_s']:.1f} s, TO jobs {p['to_time_s']:.1f} s · solutions: "
        f"{p['validated']} validated of {p['solutions']}</p>"
    )
    if p.get("simulate"):
        summary += (
            f"<p>MuJoCo rollouts: executed {p['executed']} of {p['simulated']} simulated"
            f" · {p['sim_pending']} pending · {p['sim_failed']} sim jobs failed · "
            f"{p['sim_time_s']:.1f} s</p>"
        )
    depth_rows = [
        [str(d["depth"]), str(d["nodes"]), str(d["feasible"]), str(d["pruned"]), str(d["failed"]),
         str(d["goal"])]
        for d in report["depths"]
    ]  # fmt: skip
    depths = _table(["depth", "nodes", "feasible", "pruned", "failed", "goal"], depth_rows)
    times = report["solve_times"]
    hist = histogram_svg(times.get("kin", []), "kinematic (8)") + histogram_svg(
        times.get("to", []), "trajectory optimisation (10)"
    )
    sol_rows = []
    for rank, s in enumerate(report["solutions"], start=1):
        links = "–"
        if s["id"] in played:
            links = (
                f'<a href="{PLAYBACK}#solution={s["id"]}">play</a> · '
                f'<a href="{plot_name(s["id"])}">plot</a>'
            )
        seq = esc(sequence_label(s["modes"], report["scenario_text"]))
        sol_rows.append(
            [str(rank), f"#{s['id']}", "validated" if s["validated"] else "failed",
             esc(s.get("sim", "-")),
             _num(s["cost"]), _num(s["j_kin"]), _num(s["j_to"]), _num(s["j_res"], ".2e"),
             _num(s["solve_time_s"], ".1f"), f'<span title="{esc(chr(10).join(s["modes"]))}">'
             f"{seq}</span>", links]
        )  # fmt: skip
    headers = ["rank", "solution", "verdict", "sim", "J", "J_kin", "J_TO", "J_res",
               "TO time [s]", "sequence (changed interfaces)", "playback"]  # fmt: skip
    sols = _table(headers, sol_rows) if sol_rows else "<p>No solutions.</p>"
    fam_rows = [
        [esc(f["family"]), str(f["count"]),
         f'<a href="{PLAYBACK}#solution={f["best"]}">play #{f["best"]}</a>'
         if f["best"] in played else f"solution {f['best']}"]
        for f in report.get("families", [])
    ]  # fmt: skip
    fam_headers = ["family", "validated", "best solution"]
    if p.get("simulate"):  # the executed share of the family's simulated solutions
        fam_headers.insert(2, "executed in MuJoCo")
        for row, f in zip(fam_rows, report.get("families", []), strict=True):
            share = f["executed"] / f["simulated"] if f["simulated"] else None
            cell = f"{f['executed']} of {f['simulated']}"
            row.insert(2, cell + (f" ({share:.0%})" if share is not None else ""))
    fams = _table(fam_headers, fam_rows) if fam_rows else "<p>No validated solutions.</p>"
    fake = FAKE_TITLE if banner else ""
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>locoman run {p["run_id"]}{fake}</title>
<style>
body {{ font: 14px/1.4 system-ui, sans-serif; margin: 20px; color: #222; }}
table {{ border-collapse: collapse; margin: 8px 0 16px; }}
th, td {{ border: 1px solid #ccc; padding: 3px 8px; text-align: left; vertical-align: top; }}
th {{ background: #f0f0f0; }} svg {{ max-width: 48%; height: auto; }}
.fake {{ background: #c00; color: #fff; font-weight: bold; padding: 6px 10px; }}
</style></head>
<body>
<h1>locoman run {p["run_id"]}{fake}</h1>
{summary}
<h2>Tree size per depth</h2>
{depths}
<h2>Solver time per job</h2>
{hist}
<h2>Behaviour families</h2>
{fams}
<h2>Solutions, ranked by J = J_kin + J_TO</h2>
{sols}
</body></html>
"""


def write_report(
    report: dict, trajectories: dict[int, Trajectory], out_dir: str | os.PathLike
) -> list[Path]:
    """Write index, playback page and plots into ``out_dir``; returns the files written."""
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise LocomanError(f"{out}: cannot create the report directory ({exc.strerror})") from None
    written = []
    ranked = [s for s in report["solutions"] if s["id"] in trajectories]
    if ranked:
        playbacks = [
            Playback(
                str(s["id"]),
                f"solution #{s['id']} · J {s['cost']:.4g}"
                + (FAKE_TITLE if s.get("solver") in FAKE_SOLVERS else ""),
                trajectories[s["id"]],
            )
            for s in ranked
        ]
        p = report["progress"]
        fake = FAKE_TITLE if p.get("fake") else ""
        write_show(playbacks, out / PLAYBACK, heading=f"locoman run {p['run_id']}{fake}")
        written.append(out / PLAYBACK)
        for s in ranked:
            write_plot(trajectories[s["id"]], out / plot_name(s["id"]), f"solution #{s['id']}")
            written.append(out / plot_name(s["id"]))
    index = out / "index.html"
    index.write_text(render_index(report, {s["id"] for s in ranked}), encoding="utf-8")
    return [index, *written]
