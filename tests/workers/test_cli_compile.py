"""``locoman compile``: exit 0 when every entry exists, 1 naming a failed compile, 2 on a
bad scenario; nothing to do at depth 0."""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
from pathlib import Path

from locoman.common.scenario_files import load_scenario

LOCOMAN = str(Path(sys.executable).with_name("locoman"))


def _compile(tmp_path: Path, *args: str, cc: str = "gcc"):
    env = {**os.environ, "LOCOMAN_CACHE_DIR": str(tmp_path / "cache"), "CC": cc}
    return subprocess.run(
        [LOCOMAN, "compile", *args], capture_output=True, text=True, timeout=600, env=env
    )


def test_a_failed_compile_exits_1_and_an_entry_on_disk_exits_0(tmp_path, monkeypatch):
    """With a compiler that fails, the depth-1 entry is reported failed with the
    compiler's exit (exit 1); once the entry is on disk (a folder with its meta.json) it
    is reported cached (exit 0) and no compiler runs."""
    cc = tmp_path / "cc"
    cc.write_text(f"#!/bin/sh\necho $$ >> {tmp_path / 'calls'}\nexit 3\n")
    cc.chmod(cc.stat().st_mode | stat.S_IEXEC)
    out = _compile(tmp_path, "scenario1", "--depth", "1", "--json", cc=str(cc))
    assert out.returncode == 1, out.stderr
    doc = json.loads(out.stdout)
    [entry] = doc["entries"]
    assert not doc["ok"] and entry["state"] == "failed" and "exited 3" in entry["error"]
    assert entry["scenarios"] == ["scenario1"] and entry["depth"] == 1
    monkeypatch.setenv("LOCOMAN_CACHE_DIR", str(tmp_path / "cache"))
    from locoman.workers.kinematic.compiled import entry_folder

    folder = entry_folder(load_scenario("scenario1"), 1)
    assert folder.name == entry["entry"] and not folder.exists()
    folder.mkdir()
    (folder / "meta.json").write_text("{}")
    again = _compile(tmp_path, "scenario1", "--depth", "1", cc=str(cc))
    assert again.returncode == 0, again.stderr
    assert f"{folder.name} (depth 1) cached" in again.stdout
    assert len((tmp_path / "calls").read_text().split()) == 1


def test_depth_0_and_bad_scenarios(tmp_path):
    """Depth 0 compiles nothing (exit 0); an unknown scenario is one line, exit 2."""
    out = _compile(tmp_path, "scenario1", "--depth", "0")
    assert out.returncode == 0 and "nothing to compile" in out.stdout
    bad = _compile(tmp_path, "no_such_scenario")
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1
    assert "no_such_scenario" in bad.stderr and "Traceback" not in bad.stderr
