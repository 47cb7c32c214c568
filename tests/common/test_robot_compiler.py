"""The compiler supervisor: a compile never outlives the process that waits for it."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

from locoman.common.robot.compiler import run_compiler

#: A parent that runs a long "compile" (a shell that records its pid, then sleeps).
PARENT = """
import sys
from locoman.common.robot.compiler import run_compiler
run_compiler(["sh", "-c", "echo $$ > " + sys.argv[1] + "; exec sleep 120"])
"""


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    with open(f"/proc/{pid}/stat") as f:  # a zombie is not running
        return f.read().split()[2] != "Z"


def test_a_killed_parent_takes_its_compile_with_it(tmp_path):
    """SIGKILL of the process waiting for a compile kills the compiler too, within 2 s."""
    pidfile = tmp_path / "pid"
    parent = subprocess.Popen([sys.executable, "-c", PARENT, str(pidfile)])
    deadline = time.monotonic() + 30
    while not (pidfile.exists() and pidfile.read_text().strip()):
        assert time.monotonic() < deadline, "the compile never started"
        time.sleep(0.05)
    compiler = int(pidfile.read_text())
    assert _alive(compiler)
    parent.send_signal(signal.SIGKILL)
    parent.wait()
    deadline = time.monotonic() + 2
    while _alive(compiler) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _alive(compiler)


def test_a_compile_returns_the_compilers_exit_code_and_output(tmp_path):
    """Without a signal the supervisor waits: the compiler's code and stderr come back."""
    out = run_compiler(["sh", "-c", "echo oops >&2; exit 3"])
    assert out.returncode == 3 and "oops" in out.stderr
    assert run_compiler(["true"]).returncode == 0
