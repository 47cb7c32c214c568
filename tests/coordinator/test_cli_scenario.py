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


def test_list_names_both():
    """`scenario list` prints the shipped scenario names."""
    out = run("scenario", "list")
    assert out.returncode == 0 and out.stdout.split() == ["scenario1", "scenario2"]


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
    assert out.returncode == 2 and "valid: scenario1, scenario2" in out.stderr
