"""Solver-process settings: one BLAS/OpenMP thread, and a heap that reuses freed blocks."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from locoman.workers import runtime

#: Allocates and touches a 64 MB block 5 times (as MUMPS does per factorisation) and
#: prints the minor page faults of the last 4 rounds.
CHURN = """
import resource, sys
from locoman.workers import runtime
if sys.argv[1] == "keep":
    assert runtime.keep_heap()
def churn():
    b = bytearray(64 << 20)
    b[::4096] = b"x" * len(b[::4096])
churn()
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(4):
    churn()
print(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
"""


def _faults(mode: str) -> int:
    out = subprocess.run(
        [sys.executable, "-c", CHURN, mode],
        capture_output=True,
        text=True,
        check=True,
        cwd=os.path.dirname(os.path.dirname(os.path.dirname(__file__))),
    )
    return int(out.stdout.strip())


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc mallopt")
def test_keep_heap_reuses_freed_blocks():
    """With ``keep_heap`` a freed 64 MB block is reused: its pages fault once, not per round."""
    default, kept = _faults("default"), _faults("keep")
    pages = (64 << 20) // 4096
    assert default >= 3 * pages  # glibc: a fresh mmap per round, every page faults again
    assert kept < pages // 4


def test_configure_sets_one_thread(monkeypatch):
    """``configure_solver_process`` sets OMP/OpenBLAS/MKL to one thread, once."""
    for k in runtime.THREAD_ENV:
        monkeypatch.setenv(k, "4")
    monkeypatch.setattr(runtime, "_done", False)
    monkeypatch.setenv("LOCOMAN_KEEP_HEAP", "0")
    runtime.configure_solver_process()
    assert {k: os.environ[k] for k in runtime.THREAD_ENV} == runtime.THREAD_ENV
    os.environ["OMP_NUM_THREADS"] = "3"
    runtime.configure_solver_process()  # idempotent: a second call changes nothing
    assert os.environ["OMP_NUM_THREADS"] == "3"
