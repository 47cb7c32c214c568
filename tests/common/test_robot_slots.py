"""Compiler slots: the memory rule, a held slot makes the next compile wait, the kernel
frees a killed holder's slot."""

from __future__ import annotations

import os
import subprocess
import sys
import time

import pytest

from locoman.common.robot import slots
from locoman.common.robot.slots import compile_need_gib, grantable, held_slots

#: Holds a slot of argv[1] and touches argv[2] once granted; then sleeps until killed.
HOLDER = """
import logging, pathlib, sys, time
from locoman.common.robot.slots import compiler_slot
logging.basicConfig(level=logging.INFO)
with compiler_slot(pathlib.Path(sys.argv[1])):
    pathlib.Path(sys.argv[2]).touch()
    time.sleep(600)
"""


def test_one_compile_always_runs_and_each_more_needs_its_share_of_memory():
    """No slot held: granted whatever the memory; h held: granted iff MemAvailable is at
    least (h + 1) × the per-compile share; unknown memory: one at a time."""
    assert grantable([], None, 3.5) and grantable([], 0.1, 3.5)
    assert grantable([3.5], 7.0, 3.5) and not grantable([3.5], 6.9, 3.5)
    assert grantable([3.5] * 3, 14.0, 3.5) and not grantable([3.5] * 3, 13.9, 3.5)
    assert not grantable([3.5], None, 3.5)


def test_a_large_c_file_needs_its_share_and_blocks_by_it(tmp_path, monkeypatch):
    """A compile's need grows with its C source (the depth-3 NLP's 74 MB: ~15 GiB, not
    4); a running compile that needs 13 GiB keeps a 4 GiB one waiting below 17 GiB."""
    monkeypatch.delenv("LOCOMAN_GCC_GIB", raising=False)
    small, big = tmp_path / "small.c", tmp_path / "big.c"
    small.write_text("int f(void) { return 0; }\n")
    with open(big, "wb") as f:
        f.truncate(74_400_000)
    assert compile_need_gib(["gcc", "-O1", str(small), "-o", "x.so"]) == slots.GIB_PER_COMPILE
    assert compile_need_gib(["gcc", str(big)]) >= 13.07
    assert not grantable([13.1], 16.9, 4.0) and grantable([13.1], 17.1, 4.0)


def test_the_per_compile_share_comes_from_the_environment(monkeypatch):
    """``LOCOMAN_GCC_GIB`` sets the share; a non-positive or non-number one is refused."""
    monkeypatch.setenv("LOCOMAN_GCC_GIB", "2")
    assert slots.gib_per_compile() == 2.0
    for bad in ("0", "-1", "many"):
        monkeypatch.setenv("LOCOMAN_GCC_GIB", bad)
        with pytest.raises(ValueError, match="LOCOMAN_GCC_GIB"):
            slots.gib_per_compile()
    monkeypatch.delenv("LOCOMAN_GCC_GIB")
    assert slots.gib_per_compile() == slots.GIB_PER_COMPILE


def _wait(cond, what: str, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < deadline, what
        time.sleep(0.05)


def test_a_second_compile_waits_until_the_holder_is_killed(tmp_path):
    """With a share larger than any host's memory, a second process waits for the slot
    the first holds, and gets it once the first is killed with SIGKILL."""
    folder = tmp_path / "slots"
    env = {**os.environ, "LOCOMAN_GCC_GIB": "1000000"}
    marks = [tmp_path / "first", tmp_path / "second"]
    procs = []
    try:
        procs.append(
            subprocess.Popen([sys.executable, "-c", HOLDER, str(folder), marks[0]], env=env)
        )
        _wait(marks[0].exists, "the first holder got no slot")
        assert held_slots(folder) == 1 and slots.held_needs(folder) == [1000000.0]
        second = subprocess.Popen(
            [sys.executable, "-c", HOLDER, str(folder), marks[1]],
            env=env,
            stderr=subprocess.PIPE,
            text=True,
        )
        procs.append(second)
        assert "waiting for a compiler slot" in second.stderr.readline()
        assert not marks[1].exists()
        procs[0].kill()
        procs[0].wait()
        _wait(marks[1].exists, "the second holder never got the freed slot")
        assert held_slots(folder) == 1
    finally:
        for p in procs:
            p.kill()
            p.wait()
    assert held_slots(folder) == 0
