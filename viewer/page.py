"""``locoman show``: one self-contained, offline HTML page that plays trajectories.

The page has the layout of meshcat's static HTML export (meshcat's viewer script
inlined, then the scene's commands replayed into ``MeshCat.Viewer``) without a
meshcat server in between: the commands are built in-process (``viewer.scene``) and
embedded as base64 msgpack. The robot meshes are sent once; each trajectory adds one
``set_animation`` command, so a page with several solutions stays small. Below the 3-D
view: play/pause, a time slider, speed, loop, the mode timeline and a legend.

A playback may carry an overlay (``locoman show PLAN --overlay SIM.npz``): a simulation
of the plan drawn as a second, translucent robot and box on the same clock, with its
own mode timeline under the plan's; the page then runs over the longer of the two.
"""

from __future__ import annotations

import base64
import html
import json
import os
from dataclasses import dataclass
from pathlib import Path

import meshcat

from locoman.common.errors import LocomanError
from locoman.common.trajectory import Trajectory
from locoman.viewer import scene, timeline
from locoman.viewer.meshes import visual_robot

_STATIC = Path(__file__).with_name("static")
SPEEDS = (0.1, 0.25, 0.5, 1.0, 2.0)
PLAN_LABEL, OVERLAY_LABEL = "plan", "simulation (MuJoCo)"


@dataclass(frozen=True)
class Playback:
    """One trajectory of a page: ``key`` selects it (``#solution=KEY``), ``title`` heads it;
    ``overlay`` (a simulation of it) plays with it on the translucent robot."""

    key: str
    title: str
    trajectory: Trajectory
    overlay: Trajectory | None = None


def check_overlay(plan: Trajectory, overlay: Trajectory, name: str = "the overlay") -> None:
    """Raise ``LocomanError`` unless ``overlay`` is a motion of ``plan``'s problem: the same
    scenario text, interfaces and modes (what a rollout of the plan records)."""
    if overlay.scenario != plan.scenario:
        theirs, ours = overlay.scenario_obj().name, plan.scenario_obj().name
        detail = f" ({theirs!r}, the plan's is {ours!r})" if theirs != ours else ""
        raise LocomanError(f"{name}: its scenario differs from the plan's{detail}")
    if overlay.interfaces != plan.interfaces:
        raise LocomanError(
            f"{name}: its interfaces ({', '.join(overlay.interfaces)}) differ from the "
            f"plan's ({', '.join(plan.interfaces)})"
        )
    if overlay.modes != plan.modes:
        raise LocomanError(f"{name}: its modes differ from the plan's (not a rollout of it)")


def _b64(blob: bytes) -> str:
    return base64.b64encode(blob).decode("ascii")


def _meshcat_js() -> str:
    path = Path(meshcat.viewer_assets_path()) / "dist" / "main.min.js"
    return path.read_text(encoding="utf-8")


def page_data(playbacks: list[Playback]) -> dict:
    """The JSON the page script reads: scene commands, then one entry per playback."""
    if not playbacks:
        raise LocomanError("nothing to show: no trajectory")
    robot = visual_robot()
    first = playbacks[0].trajectory
    if any(p.trajectory.interfaces != first.interfaces for p in playbacks):
        raise LocomanError("the trajectories of one page must share their interfaces")
    solutions = []
    for p in playbacks:
        traj, sim = p.trajectory, p.overlay
        newton = scene.ARROW_LENGTH / scene.arrow_scale(traj)  # the largest force [N]
        entry = {
            "key": p.key,
            "title": p.title,
            "duration": float(traj.t[-1]),
            "bands": [b.to_dict() for b in timeline.bands(traj)],
            "arrow": f"force arrows: {scene.ARROW_LENGTH:.1f} m = {newton:.0f} N",
            "overlay": None,
        }
        if sim is not None:
            check_overlay(traj, sim)
            # one clock over the longer motion; the plan then holds its final pose
            entry["duration"] = max(entry["duration"], float(sim.t[-1]))
            entry["overlay"] = {
                "duration": float(sim.t[-1]),
                "bands": [b.to_dict() for b in timeline.bands(sim)],
            }
            entry["arrow"] = entry["arrow"].replace("force arrows", f"force arrows ({PLAN_LABEL})")
        entry["animation"] = _b64(scene.animation_command(traj, robot, sim))
        solutions.append(entry)
    overlaid = any(p.overlay is not None for p in playbacks)
    return {
        "scene": [_b64(c) for c in scene.scene_commands(first, robot)],
        "target": list(scene.TARGET),
        "interfaces": [
            {"name": n, "color": scene.interface_color(k)} for k, n in enumerate(first.interfaces)
        ],
        "solutions": solutions,
        # The translucent robot and box: made in the page from the first robot's meshes.
        "overlay": {
            "root": ["locoman", scene.OVERLAY],
            "meshes": [m.name for m in robot.meshes],
            "color": f"#{scene.OVERLAY_COLOR:06x}",
            "opacity": scene.OVERLAY_OPACITY,
            "labels": [PLAN_LABEL, OVERLAY_LABEL],
        }
        if overlaid
        else None,
    }


def render(playbacks: list[Playback], heading: str = "locoman") -> str:
    """The whole page as one string (no external resource: scripts, styles, data inline)."""
    content = page_data(playbacks)
    overlaid = content["overlay"] is not None
    data = json.dumps(content).replace("</", "<\\/")
    options = "".join(
        f'<option value="{i}">{html.escape(p.title)}</option>' for i, p in enumerate(playbacks)
    )
    select = f'<select id="lm-select">{options}</select>' if len(playbacks) > 1 else ""
    speeds = "".join(
        f'<option value="{s}"{" selected" if s == 1.0 else ""}>{s:g}×</option>' for s in SPEEDS
    )
    css = (_STATIC / "player.css").read_text(encoding="utf-8")
    js = (_STATIC / "player.js").read_text(encoding="utf-8")
    return f"""<!DOCTYPE html>
<html lang="en">
<head><meta charset="utf-8"><title>{html.escape(heading)}</title>
<style>{css}</style></head>
<body{' class="lm-overlay"' if overlaid else ""}>
<div id="lm-header">{select}<span id="lm-title"></span></div>
<div id="meshcat-pane"></div>
<div id="lm-bottom">
  <div id="lm-controls">
    <button id="lm-play" type="button">play</button>
    <input id="lm-slider" type="range" min="0" max="1000" value="0" aria-label="time">
    <span id="lm-time"></span>
    <label>speed <select id="lm-speed">{speeds}</select></label>
    <label><input id="lm-loop" type="checkbox" checked> loop</label>
  </div>
{_timeline_rows(overlaid)}
  <div id="lm-final-label"></div>
  <div id="lm-legend"></div>
</div>
<script>{_meshcat_js()}</script>
<script type="application/json" id="lm-data">{data}</script>
<script>{js}</script>
</body>
</html>
"""


def _timeline_rows(overlay: bool) -> str:
    """The mode timeline; with an overlay, the plan's and the simulation's, labelled."""
    tip = "mode timeline: one band per stage"
    if not overlay:
        return (
            f'  <div class="lm-row"><div id="lm-timeline" class="lm-timeline" title="{tip}"></div>'
            + "</div>"
        )
    rows = []
    for row_id, box_id, label in (
        ("lm-plan-row", "lm-timeline", PLAN_LABEL),
        ("lm-overlay-row", "lm-overlay-timeline", OVERLAY_LABEL),
    ):
        rows.append(
            f'  <div class="lm-row" id="{row_id}"><span class="lm-row-label">{label}</span>'
            f'<div id="{box_id}" class="lm-timeline" title="{label} {tip}"></div></div>'
        )
    return "\n".join(rows)


def write_show(playbacks: list[Playback], out: str | os.PathLike, heading: str = "locoman") -> int:
    """Write the page to ``out`` (must end in .html); returns its size in bytes."""
    out = Path(out)
    if out.suffix.lower() not in (".html", ".htm"):
        raise LocomanError(f"{out}: the playback file must end in .html")
    text = render(playbacks, heading)
    try:
        out.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise LocomanError(f"{out}: cannot write ({exc.strerror})") from None
    return out.stat().st_size
