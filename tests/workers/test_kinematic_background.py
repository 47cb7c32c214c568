"""Background compilation of problem (8): the lock file, the interpreted solver meanwhile,
and a failed compile that leaves the interpreted solver in place."""

from __future__ import annotations

import os
import socket
import stat
import subprocess
import sys
import time

from locoman.common.scenario_files import load_scenario
from locoman.workers.kinematic import background
from locoman.workers.kinematic.background import BackgroundSolver, _take_lock

S1 = load_scenario("scenario1")


def test_lock_is_exclusive_and_a_stale_one_is_taken_over(tmp_path):
    """A second taker is refused while the lock is fresh and wins once it is stale."""
    lock = tmp_path / "kin1_x.lock"
    assert _take_lock(lock) and lock.exists()
    assert not _take_lock(lock)
    old = time.time() - background.LOCK_STALE_S - 1
    os.utime(lock, (old, old))
    assert _take_lock(lock)


def test_a_lock_whose_holder_died_is_taken_over_at_once(tmp_path):
    """A fresh lock naming a dead process of this host is stale; one naming a live process
    (or another host's) is not, however long its compile takes."""
    lock = tmp_path / "kin2_x.lock"
    gone = subprocess.Popen([sys.executable, "-c", "pass"])
    gone.wait()
    lock.write_text(f"{gone.pid} {socket.gethostname()}\n")
    assert _take_lock(lock)
    assert lock.read_text().split() == [str(os.getpid()), socket.gethostname()]
    lock.write_text(f"{gone.pid} elsewhere\n")
    assert not _take_lock(lock)
    lock.write_text(f"{os.getppid()} {socket.gethostname()}\n")
    assert not _take_lock(lock)


def _compiler(tmp_path, body: str) -> str:
    cc = tmp_path / "cc"
    cc.write_text(f"#!/bin/sh\n{body}\n")
    cc.chmod(cc.stat().st_mode | stat.S_IEXEC)
    return str(cc)


def test_failed_compile_keeps_the_interpreted_solver(tmp_path, monkeypatch):
    """With a compiler that fails, the solver is the interpreted one before and after the
    background compile, the lock is released and no cache entry appears."""
    monkeypatch.setenv("LOCOMAN_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("LOCOMAN_KIN_COMPILE", "1")
    monkeypatch.setenv("CC", _compiler(tmp_path, "sleep 1; exit 1"))
    s = BackgroundSolver(S1, 1)
    first = s.get()
    assert first is not None and not s.compiled and s.lock.exists()
    after = s.wait(timeout=60)
    assert after is first and not s.compiled
    assert not s.lock.exists() and not (s.folder / "meta.json").exists()
    assert not list(s.folder.parent.glob(".build-*"))  # the staging directory is gone


def test_fresh_lock_of_another_process_is_respected(tmp_path, monkeypatch):
    """While another process holds a fresh lock this one starts no compile of its own."""
    monkeypatch.setenv("LOCOMAN_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("LOCOMAN_KIN_COMPILE", "1")
    marker = tmp_path / "called"
    monkeypatch.setenv("CC", _compiler(tmp_path, f"touch {marker}; exit 1"))
    from locoman.workers.kinematic.compiled import entry_folder

    folder = entry_folder(S1, 1)
    lock = folder.with_name(folder.name + ".lock")
    assert _take_lock(lock)
    s = BackgroundSolver(S1, 1)
    assert s.get() is not None and s._thread is None
    s.wait(timeout=10)
    assert not marker.exists() and lock.exists()


def test_no_compile_when_switched_off(tmp_path, monkeypatch):
    """``LOCOMAN_KIN_COMPILE=0``: interpreted, no lock, no thread."""
    monkeypatch.setenv("LOCOMAN_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("LOCOMAN_KIN_COMPILE", "0")
    s = BackgroundSolver(S1, 1)
    assert s.get() is not None and s._thread is None and not s.lock.exists()


def test_background_compile_switches_to_the_compiled_solver(tmp_path, monkeypatch):
    """A real background compile (gcc at -O0 to keep it short): ``get`` serves the
    interpreted solver first and the compiled one after, with the same verdict and
    configuration on a depth-1 prefix; a second process loads the entry at once."""
    from locoman.workers.kinematic import problem as problem_module
    from locoman.workers.kinematic.problem import build
    from locoman.workers.kinematic.solve import solve
    from tests.workers.test_kinematic import LIFT, prefix

    monkeypatch.setattr(problem_module, "_NLPS", {})  # keep the suite's solvers out of it
    monkeypatch.setenv("LOCOMAN_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("LOCOMAN_KIN_COMPILE", "1")
    args = 'exec gcc $(echo "$@" | sed "s/-O1/-O0/")'
    monkeypatch.setenv("CC", _compiler(tmp_path, args))
    s = BackgroundSolver(S1, 1)
    interpreted = s.get()
    assert not s.compiled and s._thread is not None
    compiled = s.wait(timeout=600)
    assert s.compiled and compiled is not interpreted and not s.lock.exists()
    p = prefix(S1, LIFT[:2])
    results = []
    for nlp in (interpreted, compiled):
        problem = build(S1, p)
        problem.nlp = nlp
        results.append(solve(problem, retries=0))
    a, b = results
    assert a.feasible and b.feasible and a.iterations == b.iterations
    assert abs(a.j_kin - b.j_kin) < 1e-9
    again = BackgroundSolver(S1, 1)
    assert again.compiled and again._thread is None
