"""`locoman scenario list|show` through the real console entry point."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

LOCOMAN = [sys.executable, "-m", "coordinator"]


def run(*args):
    return subprocess.run([*LOCOMAN, *args], capture_output=True, text=True, timeout=120)


def test_show_json_reports_48_modes():
    """`scenario show scenario1 --json` reports 48 modes and 5 active interfaces."""
    out = run("scenario", "show", "scenario1", "--json")
    assert out.returncode == 0, out.stderr
    info = json.loads(out.stdout)
    assert info["modes"] == 48 and len(info["interfaces"]["active"]) == 5
    assert set(info) >= {
        "name",
        "interfaces",
        "modes",
        "initial_mode",
        "successors_of_initial",
        "goal_modes",
        "max_changes",
    }


def test_scenario2_goal_modes_all_stand():
    """`scenario show scenario2 --json` counts only goal modes with a foot on the floor."""
    from locoman.common.modes import all_modes, is_goal_mode
    from locoman.common.scenario_files import load_scenario

    out = run("scenario", "show", "scenario2", "--json")
    assert out.returncode == 0, out.stderr
    sc = load_scenario("scenario2")
    standing = [
        m
        for m in all_modes(sc)
        if m["box_bottom"].partner == "tabletop"
        and not (m["left_foot"].free and m["right_foot"].free)
    ]
    assert json.loads(out.stdout)["goal_modes"] == len(standing) == 12
    assert all(is_goal_mode(m, sc) for m in standing)


def test_unknown_support_interface_is_one_line_exit_2(tmp_path):
    """`[goal] support = ["nose"]` exits 2 with one line listing the valid interfaces."""
    from locoman.common.scenario_files import resolve

    text = (
        resolve("scenario1")
        .read_text()
        .replace('support = ["left_foot", "right_foot"]', 'support = ["nose"]')
    )
    path = tmp_path / "nose.toml"
    path.write_text(text)
    out = run("scenario", "show", str(path))
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "goal.support" in lines[0] and "nose" in lines[0]
    assert "valid: left_hand, right_hand, left_foot, right_foot" in lines[0]


def test_list_names_the_paper_scenes_and_a_zoo_each_with_its_description():
    """`scenario list` prints the paper's two scenes and at least eight more, one line
    each with its one-line description; `--json` maps name to description."""
    from locoman.common.scenario_files import load_scenario

    out = run("scenario", "list")
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    names = [line.split()[0] for line in lines]
    assert {"scenario1", "scenario2"} <= set(names) and len(names) >= 10
    for name, line in zip(names, lines, strict=True):
        assert line.split(None, 1)[1] == load_scenario(name).description
    as_json = json.loads(run("scenario", "list", "--json").stdout)
    assert list(as_json) == names


def test_the_zoo_spans_the_scene_axes():
    """The shipped scenes span tables 0.5-1.6 m, boxes 0.5-3 kg of at least three shapes,
    a box off-centre and turned, a table to the side and a narrow goal region."""
    from locoman.common.scenario_files import load_scenario, scenario_names

    scenes = [load_scenario(n) for n in scenario_names()]
    tops = [s.table.top for s in scenes]
    masses = [s.box.mass for s in scenes]
    assert min(tops) <= 0.5 and max(tops) >= 1.6
    assert min(masses) <= 0.5 and max(masses) >= 3.0
    shapes = {tuple(sorted(round(x / max(s.box.size), 2) for x in s.box.size)) for s in scenes}
    assert len(shapes) >= 3
    assert any(s.box.initial_yaw != 0 and s.box.initial_position[1] != 0 for s in scenes)
    assert any(s.table.center_xy[1] - s.table.size[1] / 2 > 0 for s in scenes)  # to the side
    assert any(
        (s.goal.region_x[1] - s.goal.region_x[0]) * (s.goal.region_y[1] - s.goal.region_y[0])
        <= 0.01
        for s in scenes
    )


@pytest.mark.parametrize(
    "content,needle",
    [
        ("[[[", "not valid TOML"),
        ("name = 'x'", "missing"),
    ],
)
def test_malformed_file_is_one_line_exit_2(tmp_path, content, needle):
    """A malformed file gives one stderr line naming the file, exit code 2, no traceback."""
    path = tmp_path / "broken.toml"
    path.write_text(content)
    out = run("scenario", "show", str(path))
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "broken.toml" in lines[0] and needle in lines[0]
    assert "Traceback" not in out.stderr


def test_unknown_name_exit_2():
    """An unknown scenario name exits 2 with the valid names."""
    out = run("scenario", "show", "nope")
    assert out.returncode == 2 and "valid: " in out.stderr and "scenario1, scenario2" in out.stderr
