"""The detached compile of a kinematic cache entry, with real processes and real gcc on
the probe entry (a two-variable NLP of the same form): one compile per entry however
many processes ask, the result installed after its caller is gone, no compiler left
behind by a killed compile, a failure not retried in the background."""

from __future__ import annotations

import os
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest

from locoman.workers.kinematic.compile_entry import is_compiling, probe_spec, request
from locoman.workers.kinematic.warm import warm

#: One short process that asks for the probe entry and exits (what ``locoman kin`` does).
ASK = (
    "from locoman.workers.kinematic.compile_entry import probe_spec, request; request(probe_spec())"
)


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("LOCOMAN_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path / "cache"


def _compiler(tmp_path: Path, body: str) -> str:
    cc = tmp_path / "cc"
    cc.write_text(f"#!/bin/sh\n{body}\n")
    cc.chmod(cc.stat().st_mode | stat.S_IEXEC)
    return str(cc)


def _gated(tmp_path: Path) -> tuple[str, Path, Path]:
    """A compiler that records each call, waits for the gate file, then runs gcc -O0."""
    calls, gate = tmp_path / "calls", tmp_path / "gate"
    body = (
        f"echo $$ >> {calls}\n"
        f"while [ ! -e {gate} ]; do sleep 0.05; done\n"
        'exec gcc $(echo "$@" | sed "s/-O1/-O0/")'
    )
    return _compiler(tmp_path, body), calls, gate


def _procs() -> list[tuple[int, int, int, str]]:
    """(pid, ppid, pgid, comm) of every process."""
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            text = (d / "stat").read_text()
        except OSError:
            continue
        comm = text[text.index("(") + 1 : text.rindex(")")]
        f = text.rsplit(")", 1)[1].split()
        if f[0] != "Z":
            out.append((int(d.name), int(f[1]), int(f[2]), comm))
    return out


def _running(cc: str) -> int:
    """How many compiler calls (``sh cc …``; not the shell's own forks) run now."""
    found = {}
    for d in Path("/proc").iterdir():
        try:
            argv = (d / "cmdline").read_bytes().split(b"\0") if d.name.isdigit() else []
            f = (d / "stat").read_text().rsplit(")", 1)[1].split() if len(argv) > 1 else []
        except OSError:
            continue
        if f and argv[1] == cc.encode() and f[0] != "Z":
            found[int(d.name)] = int(f[1])
    return sum(ppid not in found for ppid in found.values())


def _until(cond, what: str, timeout: float = 120.0) -> None:
    deadline = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < deadline, what
        time.sleep(0.05)


def _solves(folder: Path) -> bool:
    import casadi as ca

    solver = ca.nlpsol(
        "probe", "ipopt", str(folder / "nlp.so"), {"print_time": False, "ipopt.print_level": 0}
    )
    x = solver(x0=[0.0, 0.0])["x"].full().ravel()
    return abs(x[0] - 1) < 1e-6 and abs(x[1] - 1) < 1e-6


def test_ten_short_processes_start_one_compile_and_leave_one_entry(cache, tmp_path, monkeypatch):
    """Ten processes in a row ask for the missing probe entry and exit while its compile
    waits at the gate: one compiler call in all, at most one compiler process at any
    look, and after the gate opens exactly one entry (a working solver), no build folder
    and a free lock."""
    cc, calls, gate = _gated(tmp_path)
    monkeypatch.setenv("CC", cc)
    spec = probe_spec()
    most = 0
    try:
        for _ in range(10):
            ask = subprocess.Popen([sys.executable, "-c", ASK])
            while ask.poll() is None:
                most = max(most, _running(cc))
                time.sleep(0.02)
            assert ask.returncode == 0
            most = max(most, _running(cc))
        _until(calls.exists, "no compile started")
        assert is_compiling(spec) and not spec.done()
    finally:
        gate.touch()
    _until(lambda: not is_compiling(spec), "the compile never ended")
    assert len(calls.read_text().split()) == 1 and most == 1
    entries = [p.name for p in spec.folder.parent.iterdir() if p.is_dir()]
    assert entries == [spec.folder.name] and spec.done() and _solves(spec.folder)
    assert not list(spec.folder.parent.glob(".build-*")) and not spec.failed.exists()
    assert request(spec) is None  # the entry exists: nothing more to do


def test_the_compile_outlives_a_killed_caller_and_installs_its_entry(cache, tmp_path, monkeypatch):
    """SIGKILL of the process that started the compile does not stop it: the detached
    compile installs the entry itself."""
    cc, calls, gate = _gated(tmp_path)
    monkeypatch.setenv("CC", cc)
    spec = probe_spec()
    caller = subprocess.Popen([sys.executable, "-c", ASK + "; import time; time.sleep(600)"])
    try:
        _until(calls.exists, "no compile started")
        caller.kill()
        caller.wait()
        assert is_compiling(spec)
    finally:
        gate.touch()
        caller.kill()
        caller.wait()
    _until(lambda: not is_compiling(spec), "the compile never ended")
    assert spec.done() and _solves(spec.folder)


def test_kill_9_of_a_compile_leaves_no_compiler_and_the_next_one_cleans_up(
    cache, tmp_path, monkeypatch
):
    """SIGKILL of the compiling process (gcc's cc1 blocked reading its input) kills the
    whole compiler group, cc1 included, and frees the lock; the next request compiles the
    entry and removes the killed compile's build folder."""
    pgid_file = tmp_path / "pgid"
    body = f"echo $$ > {pgid_file}\ntail -f /dev/null | gcc -x c -c -o /dev/null -"
    monkeypatch.setenv("CC", _compiler(tmp_path, body))
    spec = probe_spec()
    proc = request(spec)
    assert proc is not None
    try:
        _until(lambda: pgid_file.exists() and pgid_file.read_text().strip(), "no compile")
        group = int(pgid_file.read_text())

        def cc1s():
            return [p for p in _procs() if p[2] == group and p[3] == "cc1"]

        _until(lambda: cc1s(), "gcc started no cc1")
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    finally:
        proc.kill()
        proc.wait()
    try:
        _until(
            lambda: not [p for p in _procs() if p[2] == group], "the compiler group lives on", 10
        )
    finally:
        for pid, _, pgid, _ in _procs():
            if pgid == group:
                os.kill(pid, signal.SIGKILL)
    assert not [p for p in _procs() if p[3] == "cc1" and p[1] == 1 and p[2] == group]
    assert not is_compiling(spec) and not spec.done() and not spec.failed.exists()
    assert len(list(spec.folder.parent.glob(".build-*"))) == 1  # the killed one's
    monkeypatch.setenv("CC", "gcc")
    again = request(spec)
    assert again is not None and again.wait(120) == 0
    assert spec.done() and not list(spec.folder.parent.glob(".build-*"))


def test_a_failed_compile_is_not_retried_until_warm_retries_it(cache, tmp_path, monkeypatch):
    """A compiler that fails leaves the reason in ``.failed`` and no entry; later requests
    start nothing; ``warm`` (``locoman compile``) clears it and compiles the entry."""
    monkeypatch.setenv("CC", _compiler(tmp_path, "echo broken >&2; exit 3"))
    spec = probe_spec()
    first = request(spec)
    assert first is not None and first.wait(120) == 1
    assert spec.failed.exists() and "exited 3" in spec.failed.read_text()
    assert not spec.done() and request(spec) is None
    monkeypatch.setenv("CC", "gcc")
    assert warm(spec) == ("compiled", "")
    assert spec.done() and not spec.failed.exists() and _solves(spec.folder)
    assert warm(spec) == ("cached", "")
