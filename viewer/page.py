"""``locoman show``: one self-contained, offline HTML page that plays trajectories.

The page has the layout of meshcat's static HTML export (meshcat's viewer script
inlined, then the scene's commands replayed into ``MeshCat.Viewer``) without a
meshcat server in between: the commands are built in-process (``viewer.scene``) and
embedded as base64 msgpack. The robot meshes are sent once; each trajectory adds one
``set_animation`` command, so a page with several solutions stays small. Below the 3-D
view: play/pause, a time slider, speed, loop, the mode timeline and a legend.

A playback may carry overlays, each a translucent robot and box on the same clock with
its own mode timeline under the plan's: a simulation of the plan (``locoman show PLAN
--overlay SIM.npz``), or other solutions of the same scenario as ghosts (``locoman show
A.npz B.npz``, ``--ghosts``); the page then runs over the longest of them.

The page's camera frames ``scene.scene_bounds`` of everything it plays (player.js fits
it to the window's aspect ratio, again on every resize); the force arrows have one scale
per interface kind (``scene.arrow_scales``), given in the legend.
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
from locoman.viewer.forces import interface_kind
from locoman.viewer.meshes import visual_robot

_STATIC = Path(__file__).with_name("static")
SPEEDS = (0.1, 0.25, 0.5, 1.0, 2.0)
PLAN_LABEL, OVERLAY_LABEL = "plan", "simulation (MuJoCo)"
#: Vertical field of view of the page's camera [deg] (meshcat's 75° distorts the robot).
FOV = 40.0
#: What ``write_show`` writes: the page, or a video of it (``viewer.video``).
PAGE_SUFFIXES = (".html", ".htm")


@dataclass(frozen=True)
class Ghost:
    """Another solution played with a playback, translucent; ``label`` names its timeline."""

    label: str
    trajectory: Trajectory


@dataclass(frozen=True)
class Playback:
    """One trajectory of a page: ``key`` selects it (``#solution=KEY``), ``title`` heads it;
    ``overlay`` (a simulation of it) and ``ghosts`` (other solutions) play with it on
    translucent robots."""

    key: str
    title: str
    trajectory: Trajectory
    overlay: Trajectory | None = None
    ghosts: tuple[Ghost, ...] = ()

    def overlays(self) -> list[tuple[str, Trajectory]]:
        """(timeline label, trajectory) of every translucent robot, the simulation first."""
        sim = [(OVERLAY_LABEL, self.overlay)] if self.overlay is not None else []
        return sim + [(g.label, g.trajectory) for g in self.ghosts]


def check_overlay(plan: Trajectory, overlay: Trajectory, name: str = "the overlay") -> None:
    """Raise ``LocomanError`` unless ``overlay`` is a motion of ``plan``'s problem: the same
    scenario text, interfaces and modes (what a rollout of the plan records)."""
    _check_scene(plan, overlay, name, "the plan's")
    if overlay.modes != plan.modes:
        raise LocomanError(f"{name}: its modes differ from the plan's (not a rollout of it)")


def check_ghost(plan: Trajectory, ghost: Trajectory, name: str = "a ghost") -> None:
    """Raise ``LocomanError`` unless ``ghost`` can share ``plan``'s scene: the same scenario
    text (box, table) and interfaces (its modes may differ: another behaviour)."""
    _check_scene(plan, ghost, name, "the first trajectory's")


def _check_scene(plan: Trajectory, other: Trajectory, name: str, whose: str) -> None:
    """``other`` has ``plan``'s scenario text and interfaces, or ``LocomanError`` naming
    which differs (``whose``: how the message names ``plan``)."""
    if other.scenario != plan.scenario:
        theirs, ours = other.scenario_obj().name, plan.scenario_obj().name
        detail = f" ({theirs!r}, {whose} is {ours!r})" if theirs != ours else ""
        raise LocomanError(f"{name}: its scenario differs from {whose}{detail}")
    if other.interfaces != plan.interfaces:
        raise LocomanError(
            f"{name}: its interfaces ({', '.join(other.interfaces)}) differ from {whose} "
            f"({', '.join(plan.interfaces)})"
        )


def arrow_legend(traj: Trajectory) -> list[dict]:
    """Per interface kind of ``traj``: its arrow scale [N/cm] and its interfaces."""
    scales = scene.arrow_scales(traj)
    return [
        {
            "kind": kind,
            "newton_per_cm": n,
            "interfaces": [i for i in traj.interfaces if interface_kind(traj, i) == kind],
        }
        for kind, n in scales.items()
    ]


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
        traj = p.trajectory
        if p.overlay is not None:
            check_overlay(traj, p.overlay)
        for g in p.ghosts:
            check_ghost(traj, g.trajectory, g.label)
        overlays = p.overlays()
        others = [o for _, o in overlays]
        solutions.append(
            {
                "key": p.key,
                "title": p.title,
                # one clock over the longest motion; the others then hold their final pose
                "duration": max(float(x.t[-1]) for x in (traj, *others)),
                "end": float(traj.t[-1]),
                "bands": [b.to_dict() for b in timeline.bands(traj)],
                "arrows": arrow_legend(traj),
                # interfaces that slide at some stage: the legend explains their disc
                "sliding": sorted({n for b in timeline.bands(traj) for n in b.sliding}),
                "bounds": scene.scene_bounds([traj, *others], robot),
                "overlays": [
                    {
                        "label": label,
                        "index": k,
                        "duration": float(o.t[-1]),
                        "bands": [b.to_dict() for b in timeline.bands(o)],
                    }
                    for k, (label, o) in enumerate(overlays)
                ],
                "animation": _b64(scene.animation_command(traj, robot, others)),
            }
        )
    n_overlays = max(len(s["overlays"]) for s in solutions)
    return {
        "scene": [_b64(c) for c in scene.scene_commands(first, robot)],
        "target": list(scene.TARGET),
        "camera": list(scene.CAMERA),
        "fov": FOV,
        "interfaces": [
            {"name": n, "color": scene.interface_color(k), "kind": interface_kind(first, n)}
            for k, n in enumerate(first.interfaces)
        ],
        "solutions": solutions,
        # The translucent robots and boxes: made in the page from the first robot's meshes.
        "overlay": {
            "roots": [["locoman", scene.overlay_root(k)] for k in range(n_overlays)],
            "colors": [scene.overlay_color(k) for k in range(n_overlays)],
            "meshes": [m.name for m in robot.meshes],
            "opacity": scene.OVERLAY_OPACITY,
            "plan": PLAN_LABEL,
        }
        if n_overlays
        else None,
    }


def render(playbacks: list[Playback], heading: str = "locoman") -> str:
    """The whole page as one string (no external resource: scripts, styles, data inline)."""
    content = page_data(playbacks)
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
<body>
<div id="lm-header">{select}<span id="lm-title"></span>
  <button id="lm-fit" type="button" title="frame robot, box and table (key f)">fit view</button>
</div>
<div id="meshcat-pane"></div>
<div id="lm-bottom">
  <div id="lm-controls">
    <button id="lm-play" type="button">play</button>
    <input id="lm-slider" type="range" min="0" max="1000" value="0" aria-label="time">
    <span id="lm-time"></span>
    <label>speed <select id="lm-speed">{speeds}</select></label>
    <label><input id="lm-loop" type="checkbox" checked> loop</label>
  </div>
  <div id="lm-rows"></div>
  <div id="lm-final-label"></div>
  <div id="lm-legend"></div>
  <div id="lm-arrows"></div>
</div>
<script>{_meshcat_js()}</script>
<script type="application/json" id="lm-data">{data}</script>
<script>{js}</script>
</body>
</html>
"""


def write_show(playbacks: list[Playback], out: str | os.PathLike, heading: str = "locoman") -> int:
    """Write the page to ``out`` (must end in .html); returns its size in bytes."""
    out = Path(out)
    if out.suffix.lower() not in PAGE_SUFFIXES:
        raise LocomanError(f"{out}: the playback file must end in .html")
    text = render(playbacks, heading)
    try:
        out.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise LocomanError(f"{out}: cannot write ({exc.strerror})") from None
    return out.stat().st_size
