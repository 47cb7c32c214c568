"""Run the C compiler so that it never outlives the process that waits for its result.

gcc of a compiled NLP takes minutes and up to 3 GB. A worker can be stopped or killed
mid-compile (a pool stop escalates to SIGKILL after 5 s); a plain ``subprocess.run``
would leave gcc and its ``cc1`` running with nobody to install the result, and the
next process, finding the compile lock's holder dead, starts another one. So the
compiler runs under a small supervisor: the supervisor asks the kernel for SIGTERM
when its parent dies (``prctl(PR_SET_PDEATHSIG)``, Linux), starts the compiler in a
process group of its own and, on that signal, kills the whole group (driver and
``cc1``) before it exits. Elsewhere it simply waits for the compiler.
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Sequence

#: The supervisor: argv[1:] is the compiler command; exits with the compiler's code.
_SUPERVISOR = r"""
import ctypes, os, signal, subprocess, sys
parent = int(sys.argv[1])
child = subprocess.Popen(sys.argv[2:], start_new_session=True)
def stop(*_):
    try:
        os.killpg(child.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    os._exit(1)
signal.signal(signal.SIGTERM, stop)
try:
    ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGTERM))  # PR_SET_PDEATHSIG
except (AttributeError, OSError):
    pass  # not Linux: the compiler may outlive a killed parent
if os.getppid() != parent:  # the parent died before the request took effect
    stop()
sys.exit(child.wait())
"""


def run_compiler(cmd: Sequence[str]) -> subprocess.CompletedProcess:
    """Run ``cmd`` (a compiler call) under the supervisor; stdout and stderr captured."""
    return subprocess.run(
        [sys.executable, "-c", _SUPERVISOR, str(os.getpid()), *cmd],
        capture_output=True,
        text=True,
    )
