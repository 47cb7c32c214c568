"""The compiler supervisor: a compile never outlives the process that waits for it, nor a
timeout, nor a Ctrl-C."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from locoman.common.robot.compiler import CompileTimeout, run_compiler

#: A parent that runs a long "compile" (a shell that records its pid, then sleeps).
PARENT = """
import sys
import pytest

from locoman.common.robot.compiler import CompileTimeout, run_compiler
run_compiler(["sh", "-c", "echo $$ > " + sys.argv[1] + "; exec sleep 120"])
"""


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    with open(f"/proc/{pid}/stat") as f:  # a zombie is not running
        return f.read().split()[2] != "Z"


def _started(pidfile) -> int:
    deadline = time.monotonic() + 30
    while not (pidfile.exists() and pidfile.read_text().strip()):
        assert time.monotonic() < deadline, "the compile never started"
        time.sleep(0.05)
    return int(pidfile.read_text())


def _gone(pid: int) -> bool:
    deadline = time.monotonic() + 10
    while _alive(pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    return not _alive(pid)


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("LOCOMAN_CACHE_DIR", str(tmp_path / "cache"))  # the compiler slots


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


def test_a_timeout_kills_the_compiler_group(tmp_path):
    """A compile over its timeout raises CompileTimeout, and the compiler (a child of the
    compiler command, in its group) is gone: the supervisor got SIGTERM, not SIGKILL."""
    pidfile = tmp_path / "pid"
    cmd = ["sh", "-c", f"sleep 120 & echo $! > {pidfile}; wait"]
    with pytest.raises(CompileTimeout, match="ran over"):
        run_compiler(cmd, timeout_s=2)
    assert _gone(_started(pidfile))


def test_ctrl_c_of_the_supervisor_kills_the_compiler(tmp_path):
    """SIGINT reaching the supervisor (Ctrl-C in the caller's terminal) kills the compiler
    group before the supervisor exits."""
    pidfile = tmp_path / "pid"
    parent = subprocess.Popen([sys.executable, "-c", PARENT, str(pidfile)])
    try:
        compiler = _started(pidfile)
        supervisor = int(open(f"/proc/{compiler}/stat").read().rsplit(")", 1)[1].split()[1])
        assert supervisor != parent.pid
        os.kill(supervisor, signal.SIGINT)
        assert _gone(compiler)
    finally:
        parent.kill()
        parent.wait()
