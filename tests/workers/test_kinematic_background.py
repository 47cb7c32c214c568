"""Background compilation of problem (8): the interpreted solver meanwhile, another
process's compile respected, and a failed compile that leaves the interpreted solver in
place."""

from __future__ import annotations

import stat
import subprocess
import sys

from locoman.common.scenario_files import load_scenario
from locoman.workers.kinematic.background import BackgroundSolver
from locoman.workers.kinematic.compile_entry import is_compiling, kin_spec

S1 = load_scenario("scenario1")


def _compiler(tmp_path, body: str) -> str:
    cc = tmp_path / "cc"
    cc.write_text(f"#!/bin/sh\n{body}\n")
    cc.chmod(cc.stat().st_mode | stat.S_IEXEC)
    return str(cc)


def test_failed_compile_keeps_the_interpreted_solver(tmp_path, monkeypatch):
    """With a compiler that fails, the solver is the interpreted one before and after the
    detached compile, the lock is free, the failure is recorded, no cache entry appears
    and the next solver starts no compile."""
    monkeypatch.setenv("LOCOMAN_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("LOCOMAN_KIN_COMPILE", "1")
    monkeypatch.setenv("CC", _compiler(tmp_path, "sleep 1; exit 1"))
    s = BackgroundSolver(S1, 1)
    first = s.get()
    proc = s.process
    assert first is not None and not s.compiled and proc is not None
    after = s.wait(timeout=300)
    assert after is first and not s.compiled and proc.wait() == 1
    assert not is_compiling(s.spec) and not (s.folder / "meta.json").exists()
    assert s.spec.failed.exists()
    assert not list(s.folder.parent.glob(".build-*"))  # the staging directory is gone
    assert BackgroundSolver(S1, 1).process is None


#: Holds the lock of argv[1] (an entry's lock file) until killed.
HOLD = """
import fcntl, sys, time
fh = open(sys.argv[1], "a+")
fcntl.flock(fh, fcntl.LOCK_EX)
print("held", flush=True)
time.sleep(600)
"""


def test_a_compile_of_another_process_is_respected(tmp_path, monkeypatch):
    """While another process holds the entry's lock this one starts no compile of its own."""
    monkeypatch.setenv("LOCOMAN_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("LOCOMAN_KIN_COMPILE", "1")
    marker = tmp_path / "called"
    monkeypatch.setenv("CC", _compiler(tmp_path, f"touch {marker}; exit 1"))
    spec = kin_spec(S1, 1)
    spec.lock.parent.mkdir(parents=True)
    other = subprocess.Popen(
        [sys.executable, "-c", HOLD, str(spec.lock)], stdout=subprocess.PIPE, text=True
    )
    try:
        assert other.stdout.readline().strip() == "held"
        s = BackgroundSolver(S1, 1)
        assert s.get() is not None and s.process is None and is_compiling(spec)
        s.wait(timeout=1)
        assert not marker.exists() and s.process is None
    finally:
        other.kill()
        other.wait()
    assert not is_compiling(spec)


def test_no_compile_when_switched_off(tmp_path, monkeypatch):
    """``LOCOMAN_KIN_COMPILE=0``: interpreted, no lock, no compile process."""
    monkeypatch.setenv("LOCOMAN_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("LOCOMAN_KIN_COMPILE", "0")
    s = BackgroundSolver(S1, 1)
    assert s.get() is not None and s.process is None and not s.lock.exists()


def test_background_compile_switches_to_the_compiled_solver(tmp_path, monkeypatch):
    """A real detached compile (gcc at -O0 to keep it short): ``get`` serves the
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
    assert not s.compiled and s.process is not None
    compiled = s.wait(timeout=1800)
    assert s.compiled and compiled is not interpreted and not is_compiling(s.spec)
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
    assert again.compiled and again.process is None
