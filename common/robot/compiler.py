"""Run the C compiler so that it never outlives the process that waits for its result.

gcc of a compiled NLP takes minutes and up to 3.3 GB. The process that runs it can
be stopped or killed mid-compile; a plain ``subprocess.run`` would leave gcc and its
``cc1`` running with nobody to install the result (``subprocess.run`` even SIGKILLs
its child on an exception, which leaves the grandchildren behind). So the compiler
runs under a small supervisor: the supervisor asks the kernel for SIGTERM when its
parent dies (``prctl(PR_SET_PDEATHSIG)``, Linux), starts the compiler in a process
group of its own and, on SIGTERM, SIGINT or SIGHUP, kills the whole group (driver,
``cc1``, ``as``) before it exits. The caller itself only ever sends the supervisor
SIGTERM. Each compile first takes a host-wide compiler slot (``slots.py``).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

from locoman.common.robot.cachedir import default_cache_dir
from locoman.common.robot.slots import compile_need_gib, compiler_slot

#: The supervisor: argv[1] is the parent's pid, argv[2:] the compiler command; exits
#: with the compiler's code.
_SUPERVISOR = r"""
import ctypes, os, signal, subprocess, sys
parent = int(sys.argv[1])
STOPS = (signal.SIGTERM, signal.SIGINT, signal.SIGHUP)
child = None
def stop(*_):
    if child is not None:
        try:
            os.killpg(child.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    os._exit(1)
signal.pthread_sigmask(signal.SIG_BLOCK, STOPS)  # held until ``child`` is known
for s in STOPS:
    signal.signal(s, stop)
try:
    ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGTERM))  # PR_SET_PDEATHSIG
except (AttributeError, OSError):
    pass  # not Linux: the compiler may outlive a killed parent
if os.getppid() != parent:  # the parent died before the request took effect
    stop()
def unblock():
    signal.pthread_sigmask(signal.SIG_UNBLOCK, STOPS)
child = subprocess.Popen(sys.argv[2:], start_new_session=True, preexec_fn=unblock)
unblock()
sys.exit(child.wait())
"""


class CompileTimeout(OSError):
    """The compiler ran longer than its ``timeout_s`` and was killed."""


def _default_slots() -> Path:
    return default_cache_dir() / ".gcc-slots"


def run_compiler(
    cmd: Sequence[str], timeout_s: float | None = None, slots: Path | None = None
) -> subprocess.CompletedProcess:
    """Run ``cmd`` (a compiler call) under the supervisor, holding a compiler slot of
    ``slots`` (default ``<cache>/.gcc-slots``) sized to the C files it names
    (``compile_need_gib``); stdout and stderr captured.
    ``CompileTimeout`` after ``timeout_s`` [s] (the compiler's whole group is killed)."""
    folder = slots if slots is not None else _default_slots()
    with compiler_slot(folder, compile_need_gib(cmd)):
        proc = subprocess.Popen(
            [sys.executable, "-c", _SUPERVISOR, str(os.getpid()), *cmd],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            stdin=subprocess.DEVNULL,
            text=True,
        )
        try:
            out, err = proc.communicate(timeout=timeout_s)
        except BaseException as exc:  # a timeout, Ctrl-C, SystemExit of a SIGTERM handler
            proc.send_signal(signal.SIGTERM)  # the supervisor kills the compiler's group
            proc.communicate()
            if isinstance(exc, subprocess.TimeoutExpired):
                raise CompileTimeout(
                    f"{cmd[0]} ran over {timeout_s:.0f} s and was killed"
                ) from None
            raise
    return subprocess.CompletedProcess(list(cmd), proc.returncode, out, err)
