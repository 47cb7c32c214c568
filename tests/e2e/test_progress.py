"""Live progress: one updating rich bar line on an 80-column terminal, plain lines elsewhere."""

from __future__ import annotations

import io
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from locoman.coordinator.cli.progress import RunProgress

LOCOMAN = str(Path(sys.executable).with_name("locoman"))
BAR = re.compile(r"run \d+ .*\d+/200")
CONTROL = re.compile(r"[\x00-\x08\x0b-\x1f\x7f]")  # anything but \t and \n


def _state(it: int, budget: int = 10) -> dict:
    return {"run_id": 1, "scenario": "s", "status": "running", "iterations": it, "budget": budget,
            "validated": it // 3, "solutions": it // 2, "jobs_in_flight": 2, "elapsed_s": it}  # fmt: skip


def test_plain_lines_when_not_a_terminal():
    """Off a terminal the display writes plain lines (rate, ETA, validated, in flight), no control characters."""
    stream = io.StringIO()
    with RunProgress(stream, period_s=0.0) as bar:
        for it in range(0, 11, 5):
            bar.show(_state(it))
            time.sleep(0.01)
    lines = stream.getvalue().splitlines()
    assert len(lines) == 3 and not CONTROL.search(stream.getvalue())
    assert "iter 10/10" in lines[-1] and "it/s" in lines[-1] and "ETA 0:00:00" in lines[-1]
    assert "validated 3/5" in lines[-1] and "in flight 2" in lines[-1]


def test_run_with_stderr_in_a_file_has_no_carriage_return(tmp_path):
    """``locoman run`` with stderr redirected to a file writes no carriage return and no escape."""
    err = tmp_path / "err.txt"
    env = dict(os.environ, LOCOMAN_PROGRESS_EVERY="1")
    with open(err, "w") as fh:
        out = subprocess.run(
            [LOCOMAN, "run", "scenario1", "--solver", "instant", "--iterations", "200",
             "--workers", "2", "--db", str(tmp_path / "p.db")],
            stdout=subprocess.PIPE, stderr=fh, text=True, timeout=120, env=env,
        )  # fmt: skip
    text = err.read_text()
    assert out.returncode == 0, text
    assert "\r" not in text and not CONTROL.search(text)
    bars = [line for line in text.splitlines() if BAR.search(line)]
    assert len(bars) >= 2 and "iter 200/200" in bars[-1]


def _tmux(*args: str, socket: str) -> str:
    return subprocess.run(
        ["tmux", "-L", socket, *args], capture_output=True, text=True, check=True
    ).stdout


def test_one_updating_bar_line_in_80_columns(tmp_path):
    """In an 80-column tmux pane ``locoman run`` shows a single bar line that updates in place."""
    if shutil.which("tmux") is None:
        if os.environ.get("CI") == "true":
            pytest.fail("CI must run the terminal test: tmux is missing (.ci/run installs it)")
        print("skipping the tmux test: tmux is not installed (apt-get install tmux)")
        pytest.skip("tmux is not installed")
    socket = f"locoman-test-{os.getpid()}"
    command = (
        f"{LOCOMAN} run scenario1 --solver instant --iterations 200 --workers 2 "
        f"--db {tmp_path / 't.db'}; echo EXIT $?; sleep 60"
    )
    _tmux("new-session", "-d", "-x", "80", "-y", "24", "-s", "t", command, socket=socket)
    try:
        seen, most = set(), 0
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            screen = _tmux("capture-pane", "-p", "-t", "t", socket=socket)
            bars = [line for line in screen.splitlines() if BAR.search(line)]
            most = max(most, len(bars))
            seen.update(bars)
            if "EXIT" in screen:
                break
            time.sleep(0.05)
        history = _tmux("capture-pane", "-p", "-S", "-", "-t", "t", socket=socket)
    finally:
        subprocess.run(["tmux", "-L", socket, "kill-server"], capture_output=True)
    assert "EXIT 0" in history, history
    final = [line for line in history.splitlines() if BAR.search(line)]
    assert most == 1 and len(final) == 1, final  # one line, redrawn in place
    assert len(seen) >= 2, seen  # it updated
    assert "200/200" in final[0] and len(final[0].rstrip()) <= 80


def test_status_watch_off_a_terminal(tmp_path):
    """``status RUN --watch`` with stderr in a pipe prints the final state as a plain line."""
    from locoman.coordinator.queue.runner import run_embedded

    db = tmp_path / "w.db"
    run = run_embedded("scenario1", iterations=6, workers=1, db=db, solver="instant", timeout_s=60)
    out = subprocess.run(
        [LOCOMAN, "status", str(run["run_id"]), "--watch", "--db", str(db)],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert "\r" not in out.stderr and not CONTROL.search(out.stderr)
    assert "iter 6/6" in out.stderr and "iteration budget" in out.stderr
