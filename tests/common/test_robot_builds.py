"""Build folders name their owner; abandoned ones are removed, live ones kept."""

from __future__ import annotations

import os
import subprocess
import sys
import time

from locoman.common.hostpid import this_host
from locoman.common.robot.builds import ORPHAN_AGE_S, build_dir, clean_stale_builds


def _dead_pid() -> int:
    gone = subprocess.Popen([sys.executable, "-c", "pass"])
    gone.wait()
    return gone.pid


def test_only_abandoned_build_folders_are_removed(tmp_path):
    """A folder owned by a dead process of this host, and one without owner older than
    ORPHAN_AGE_S, are removed; this process's, another host's and a young ownerless one
    are kept."""
    mine = build_dir(tmp_path)
    assert (mine / "owner").read_text() == f"{os.getpid()} {this_host()}\n"
    dead, other, old, young = (tmp_path / f".build-{n}" for n in ("d", "o", "x", "y"))
    for folder in (dead, other, old, young):
        folder.mkdir()
        (folder / "nlp.c").write_text("int x;\n")
    (dead / "owner").write_text(f"{_dead_pid()} {this_host()}\n")
    (other / "owner").write_text(f"{_dead_pid()} elsewhere\n")
    then = time.time() - ORPHAN_AGE_S - 60
    os.utime(old, (then, then))
    removed = clean_stale_builds(tmp_path)
    assert sorted(removed) == sorted([dead, old])
    assert mine.exists() and other.exists() and young.exists()
    assert not dead.exists() and not old.exists()
