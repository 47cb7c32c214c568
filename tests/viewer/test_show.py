"""``locoman show`` on a real solve: one self-contained page that plays offline in Chromium,
alone or with its MuJoCo rollout overlaid (``--overlay``)."""

from __future__ import annotations

import re

import numpy as np
import pytest
from typer.testing import CliRunner

from locoman.common.scenario_files import resolve
from locoman.common.trajectory import Trajectory
from locoman.coordinator.cli import app
from tests.viewer.browser import open_page

#: What the lift's timeline must say: each stage named by the interfaces that changed.
LIFT_BANDS = [
    "c0 start",
    "c1 left_hand→box_left, right_hand→box_right",
    "c2 box_bottom→free",
]
LIFT_FINAL = "c3 box_bottom→tabletop"
TORSO = '["locoman", "robot", "torso_link_0"]'


@pytest.fixture(scope="module")
def loaded(lift_page):
    """Page state at t = 0 and t = T: canvas pixels, torso position, timeline text, errors."""
    with open_page(lift_page) as page:
        page.js("locoman.pause(); locoman.seek(0)")
        start = (
            page.canvas(),
            page.js(f"locoman.viewer.scene_tree.find({TORSO}).object.position.toArray()"),
        )
        page.js("locoman.seek(locoman.duration)")
        end = (
            page.canvas(),
            page.js(f"locoman.viewer.scene_tree.find({TORSO}).object.position.toArray()"),
        )
        bands = page.js(
            "[...document.querySelectorAll('#lm-timeline .lm-band')].map(b => b.textContent)"
        )
        final = page.js("document.getElementById('lm-final-label').textContent")
        state = {
            "start": start,
            "end": end,
            "bands": bands,
            "final": final,
            "errors": list(page.errors),
            "requests": list(page.requests),
        }
    return state  # the browser is closed: one playwright instance at a time


def test_page_is_one_small_file(lift_page):
    """The page references no external resource and stays small enough to mail (< 4 MB)."""
    text = lift_page.read_text(encoding="utf-8")
    assert not re.search(r"<(script|link|img|iframe)[^>]+(src|href)=", text)
    assert lift_page.stat().st_size < 4_000_000


def test_no_javascript_errors_offline(loaded):
    """Loaded with the network disabled, the page raises no JavaScript error and fetches nothing."""
    assert loaded["errors"] == []
    assert all(url.startswith("file://") for url in loaded["requests"]), loaded["requests"]


def test_canvas_is_not_blank(loaded):
    """The 3-D view renders something: the canvas screenshot's pixels vary."""
    pixels, _ = loaded["start"]
    assert pixels.shape[0] > 200 and pixels.std() > 10.0


def test_robot_moves_between_start_and_end(loaded):
    """The screenshots at t = 0 and t = T differ, and the robot's torso has moved."""
    (a, torso_a), (b, torso_b) = loaded["start"], loaded["end"]
    changed = (np.abs(a - b).max(axis=2) > 30).mean()  # share of visibly changed pixels
    assert changed > 0.005, changed
    assert np.linalg.norm(np.subtract(torso_a, torso_b)) > 1e-3


def test_page_names_the_modes(loaded):
    """The timeline has one band per stage named by its changed interfaces, and the final mode."""
    assert loaded["bands"] == LIFT_BANDS
    assert LIFT_FINAL in loaded["final"]


# ---------------------------------------------------------------- --overlay SIM.npz
OVERLAY = ["locoman", "overlay"]


@pytest.fixture(scope="module")
def sim_file(lift_file, tmp_path_factory):
    """The lift's MuJoCo rollout as a trajectory file (the plan's stages, 1 s longer)."""
    pytest.importorskip("mujoco")
    from locoman.workers.simulate import simulate

    path = tmp_path_factory.mktemp("sim") / "lift-sim.npz"
    simulate(Trajectory.load(lift_file)).trajectory.save(path)
    return path


@pytest.fixture(scope="module")
def overlay_file(lift_file, sim_file, tmp_path_factory):
    out = tmp_path_factory.mktemp("overlay") / "lift-overlay.html"
    args = ["show", str(lift_file), "--overlay", str(sim_file), "--out", str(out)]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    return out


@pytest.fixture(scope="module")
def overlaid(overlay_file, lift_file):
    """The overlay page's robots, timelines and torso positions over time, and its errors."""
    plan_end = float(Trajectory.load(lift_file).t[-1])
    torso = f"""[["locoman", "robot"], [...{OVERLAY}, "robot"]].map((r) =>
        locoman.viewer.scene_tree.find([...r, "torso_link_0"]).object.position.toArray())"""
    with open_page(overlay_file) as page:
        page.js("locoman.pause()")
        robots = page.js(
            f"""(() => {{
            const find = (p) => locoman.viewer.scene_tree.find(p);
            const names = Object.keys(find(["locoman", "robot"]).children);
            const mesh = (root, name) => find([...root, name, "<object>"]).object;
            const pairs = names.map((n) => [mesh(["locoman", "robot"], n),
                                            mesh([...{OVERLAY}, "robot"], n)]);
            return {{
              meshes: names.length,
              shared: pairs.filter(([a, b]) => b.isMesh && a.geometry === b.geometry).length,
              plan_opacity: Math.min(...pairs.map(([a]) => a.material.opacity)),
              overlay_opacity: Math.max(...pairs.map(([, b]) => b.material.opacity)),
              overlay_box: find([...{OVERLAY}, "box", "<object>"]).object.isMesh === true,
            }};
            }})()"""
        )
        positions = {}
        for name, t in (("start", 0.0), ("plan_end", plan_end), ("end", "locoman.duration")):
            page.js(f"locoman.seek({t})")
            positions[name] = page.js(torso)
        rows = page.js(
            """[...document.querySelectorAll('.lm-row')].map((r) => [
              r.querySelector('.lm-row-label').textContent,
              [...r.querySelectorAll('.lm-band')].map((b) => b.textContent)])"""
        )
        state = {
            "plan_end": plan_end,
            "robots": robots,
            "positions": positions,
            "rows": rows,
            "duration": page.js("locoman.duration"),
            "legend": page.js("document.getElementById('lm-legend').textContent"),
            "errors": list(page.errors),
            "requests": list(page.requests),
        }
    return state


def test_overlay_page_holds_two_robots_and_both_timelines(overlaid, sim_file):
    """The page holds a second, translucent robot and box on the plan's meshes (shared
    geometry), the labelled plan and simulation timelines, and runs over the simulation."""
    robots = overlaid["robots"]
    assert robots["meshes"] > 20 and robots["shared"] == robots["meshes"], robots
    assert robots["plan_opacity"] == 1.0 and robots["overlay_opacity"] < 0.8, robots
    assert robots["overlay_box"]
    assert overlaid["rows"] == [["plan", LIFT_BANDS], ["simulation (MuJoCo)", LIFT_BANDS]]
    assert "plan" in overlaid["legend"] and "simulation (MuJoCo)" in overlaid["legend"]
    sim_end = float(Trajectory.load(sim_file).t[-1])
    assert sim_end > overlaid["plan_end"]
    assert overlaid["duration"] == pytest.approx(sim_end, abs=1e-6)


def test_overlay_plays_on_the_plans_clock(overlaid):
    """Both robots start together, the simulated one moves on after the plan ends, and the
    planned one holds its final pose until the page's end."""
    pos = {k: np.array(v) for k, v in overlaid["positions"].items()}  # [plan, overlay] × xyz
    assert np.linalg.norm(pos["start"][0] - pos["start"][1]) < 1e-3
    assert np.allclose(pos["plan_end"][0], pos["end"][0], atol=1e-6)
    assert np.linalg.norm(pos["plan_end"][0] - pos["start"][0]) > 1e-3


def test_overlay_page_has_no_javascript_errors(overlaid):
    """The overlay page, loaded offline, raises no JavaScript error and fetches nothing."""
    assert overlaid["errors"] == []
    assert all(url.startswith("file://") for url in overlaid["requests"]), overlaid["requests"]


def test_overlay_sends_the_meshes_once(overlay_file, lift_page):
    """The overlay costs its animation only: the page grows by far less than the meshes."""
    grown = overlay_file.stat().st_size - lift_page.stat().st_size
    assert 0 < grown < 700_000, grown


def _tampered(lift_file, path, **changes):
    Trajectory.load(lift_file).replace(**changes).save(path)
    return path


@pytest.mark.parametrize(
    ("case", "needle"),
    [
        ("missing", "no such trajectory file"),
        ("not-a-trajectory", "not a readable .npz trajectory"),
        ("interfaces", "its interfaces"),
        ("scenario", "its scenario differs from the plan's"),
        ("modes", "its modes differ from the plan's"),
        ("best", "not --best"),
    ],
)
def test_mismatched_overlay_exits_2_with_one_line(case, needle, lift_file, tmp_path):
    """A missing, unreadable or mismatched overlay (other scenario, interfaces or modes), or
    one with --best: one error line, exit code 2, no page written."""
    sim = tmp_path / f"{case}.npz"
    if case == "not-a-trajectory":
        sim.write_text("not a trajectory")
    elif case == "interfaces":
        names = Trajectory.load(lift_file).interfaces
        _tampered(lift_file, sim, interfaces=names[::-1])
    elif case == "modes":
        modes = Trajectory.load(lift_file).modes
        _tampered(lift_file, sim, modes=(*modes[:-1], modes[0]))
    elif case == "scenario":
        _tampered(lift_file, sim, scenario=resolve("scenario2").read_text(encoding="utf-8"))
    target = ["1", "--best", "3"] if case == "best" else [str(lift_file)]
    out = tmp_path / "page.html"
    result = CliRunner().invoke(app, ["show", *target, "--overlay", str(sim), "--out", str(out)])
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and needle in lines[0], lines
    assert not out.exists()


# ------------------------------------------------------ ghosts: show A.npz B.npz
def test_several_files_play_as_ghosts_on_one_timeline(lift_file, sim_file, tmp_path):
    """``show A.npz B.npz`` writes one playback: A solid, B as a translucent ghost on the
    same clock, with a labelled timeline row each and the legend naming both."""
    out = tmp_path / "ghosts.html"
    result = CliRunner().invoke(app, ["show", str(lift_file), str(sim_file), "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert "2 trajectories on one timeline" in result.output
    with open_page(out, fragment="paused") as page:
        state = page.js(
            f"""({{
              keys: locoman.keys,
              overlays: locoman.overlays.map((o) => o.label),
              ghost: locoman.viewer.scene_tree.find({OVERLAY}).object.visible,
              opacity: locoman.viewer.scene_tree.find([...{OVERLAY}, "box", "<object>"])
                .object.material.opacity,
              rows: [...document.querySelectorAll('.lm-row-label')].map((r) => r.textContent),
              legend: document.getElementById('lm-legend').textContent,
              duration: locoman.duration,
            }})"""
        )
        assert page.errors == []
    label = f"{sim_file.name} · scenario1"
    assert state["keys"] == [lift_file.stem] and state["overlays"] == [label]
    assert state["ghost"] and state["opacity"] < 0.8
    assert state["rows"] == ["plan", label] and label in state["legend"]
    assert state["duration"] == pytest.approx(float(Trajectory.load(sim_file).t[-1]), abs=1e-6)


def test_a_ghost_of_another_scenario_exits_2(lift_file, tmp_path):
    """A second file of another scenario cannot share the scene: one error line, exit 2."""
    other = _tampered(
        lift_file, tmp_path / "s2.npz", scenario=resolve("scenario2").read_text(encoding="utf-8")
    )
    out = tmp_path / "g.html"
    result = CliRunner().invoke(app, ["show", str(lift_file), str(other), "--out", str(out)])
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and "its scenario differs from the first trajectory's" in lines[0]
    assert not out.exists()
