"""Build folders (``.build-*``) in the cache that name their owner, and their cleanup.

Every compile writes into a fresh ``.build-*`` folder beside its cache entry and moves
the result into place atomically; a process killed mid-compile leaves its folder
behind (the C file of the depth-1 kinematic NLP alone is tens of MB). Each folder
holds an ``owner`` file (``<pid> <host>``); ``clean_stale_builds`` removes the
folders whose owner is a process of this host that no longer runs, and folders
without an owner file once they are older than ``ORPHAN_AGE_S``.
"""

from __future__ import annotations

import logging
import shutil
import tempfile
import time
from pathlib import Path

from locoman.common.hostpid import owner_gone, owner_line

log = logging.getLogger(__name__)

PREFIX = ".build-"
#: A build folder without an owner file older than this [s] is abandoned (the longest
#: compile the cache allows, ``COMPILE_TIMEOUT_S`` of the kinematic entries, is 3 h).
ORPHAN_AGE_S = 3 * 3600.0


def build_dir(parent: Path) -> Path:
    """A fresh build folder in ``parent`` that names this process as its owner."""
    parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=parent, prefix=PREFIX))
    (tmp / "owner").write_text(owner_line())
    return tmp


def is_stale(folder: Path, now: float | None = None) -> bool:
    """Whether ``folder`` (a build folder) was abandoned by its owner."""
    try:
        return owner_gone((folder / "owner").read_text())
    except FileNotFoundError:
        try:
            return (now or time.time()) - folder.stat().st_mtime > ORPHAN_AGE_S
        except FileNotFoundError:
            return False
    except OSError:
        return False


def clean_stale_builds(parent: Path) -> list[Path]:
    """Remove the abandoned build folders of ``parent``; returns what was removed."""
    removed = []
    try:
        candidates = sorted(parent.glob(PREFIX + "*"))
    except OSError:
        return removed
    for folder in candidates:
        if folder.is_dir() and is_stale(folder):
            shutil.rmtree(folder, ignore_errors=True)
            removed.append(folder)
    if removed:
        log.info("removed %d abandoned build folders in %s", len(removed), parent)
    return removed
