"""workers.trajopt.derivatives.compile_lock: one process compiles, the others wait."""

from __future__ import annotations

import subprocess
import sys

from locoman.workers.trajopt.derivatives import compile_lock


def _try_lock_elsewhere(folder) -> bool:
    """Whether another process can take the compile lock at once (LOCK_NB)."""
    code = (
        "import fcntl, sys\n"
        f"fh = open({str(folder / '.compile.lock')!r}, 'a')\n"
        "try:\n    fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)\n"
        "except BlockingIOError:\n    sys.exit(1)\n"
    )
    return subprocess.run([sys.executable, "-c", code]).returncode == 0


def test_compile_lock_keeps_other_processes_out_until_released(tmp_path):
    """While one process holds compile_lock another cannot take it; after, it can."""
    with compile_lock(tmp_path):
        assert not _try_lock_elsewhere(tmp_path)
    assert _try_lock_elsewhere(tmp_path)
