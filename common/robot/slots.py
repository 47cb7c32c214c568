"""Host-wide compiler slots: a compile starts only when free memory holds its peak.

gcc on a compiled NLP peaks at 3.3–3.7 GiB (resident ``cc1`` of the depth-1 kinematic
NLP at ``-O1``), and more for a larger C file: 8.57 GiB for the depth-2 NLP's 48.5 MB and
13.07 GiB for the depth-3 NLP's 74.4 MB (0.176 GiB per MB, measured). Several processes
of one host may each want a compile at once. Before a compiler starts, its caller takes
one of ``MAX_SLOTS`` slot files in ``<cache>/.gcc-slots/`` with an exclusive ``flock``
(the kernel drops it when the holder exits, however it exits) and writes in it what
the compile may need (``compile_need_gib``: ``GIB_PER_COMPILE``, or ``GIB_PER_SOURCE_MB``
per MB of C source when that is more). A slot is granted when no other slot is held,
or when ``MemAvailable`` is at least this compile's need plus every running one's:
each is counted at its full peak on top of what it already uses, so the rule errs on
the side of waiting. Without ``/proc/meminfo`` compiles run one at a time.
``LOCOMAN_GCC_GIB`` overrides ``GIB_PER_COMPILE``.
"""

from __future__ import annotations

import contextlib
import fcntl
import logging
import os
import time
from collections.abc import Sequence
from pathlib import Path

from locoman.common.hostpid import owner_line

log = logging.getLogger(__name__)

#: Memory one compile may need [GiB]: the measured peak of gcc on the depth-1
#: kinematic NLP (3.67 GiB resident ``cc1``, sampled every second) plus a margin.
GIB_PER_COMPILE = 4.0
#: Memory per MB of C source [GiB]: the measured 0.176 GiB/MB of the depth-2 and depth-3
#: kinematic NLPs plus a margin.
GIB_PER_SOURCE_MB = 0.2
#: Slot files per cache directory (a bound on concurrent compiles whatever the memory).
MAX_SLOTS = 8
#: Seconds between looks while every grantable slot is taken.
POLL_S = 0.5


def gib_per_compile() -> float:
    """``$LOCOMAN_GCC_GIB`` or ``GIB_PER_COMPILE`` [GiB]."""
    text = os.environ.get("LOCOMAN_GCC_GIB", "").strip()
    if not text:
        return GIB_PER_COMPILE
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not value > 0:
        raise ValueError(f"LOCOMAN_GCC_GIB={text!r}; expected a positive number of GiB")
    return value


def mem_available_gib() -> float | None:
    """``MemAvailable`` of ``/proc/meminfo`` [GiB], or None where there is none."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) / (1 << 20)
    except (OSError, ValueError, IndexError):
        pass
    return None


def compile_need_gib(cmd: Sequence[str]) -> float:
    """What compiling ``cmd`` may need [GiB]: the per-compile share, or more for the C
    files it names (``GIB_PER_SOURCE_MB`` per MB)."""
    size = 0
    for arg in cmd:
        if str(arg).endswith(".c"):
            with contextlib.suppress(OSError):
                size += os.path.getsize(arg)
    return max(gib_per_compile(), GIB_PER_SOURCE_MB * size / 1e6)


def grantable(held_gib: Sequence[float], available_gib: float | None, need_gib: float) -> bool:
    """Whether a compile needing ``need_gib`` may start beside running ones that need
    ``held_gib`` [GiB]."""
    if not held_gib:
        return True  # one compile always runs, or nothing would ever be compiled
    if available_gib is None:
        return False
    return available_gib >= need_gib + sum(held_gib)


def _held_need(fh) -> float:
    """The need a held slot's file records (its second line) [GiB]; the share if none."""
    try:
        fh.seek(0)
        return float(fh.read().splitlines()[1])
    except (OSError, ValueError, IndexError):
        return gib_per_compile()


def _try_slots(folder: Path):
    """(a free slot's locked file or None, what the slots others hold need [GiB])."""
    mine, held = None, []
    for i in range(MAX_SLOTS):
        fh = open(folder / f"slot{i}", "a+")  # noqa: SIM115 (kept open while held)
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            held.append(_held_need(fh))
            fh.close()
            continue
        if mine is None:
            mine = fh
        else:
            fh.close()  # closing drops the lock
    return mine, held


def held_needs(folder: Path) -> list[float]:
    """What the compiles holding slots of ``folder`` now may need [GiB]."""
    folder.mkdir(parents=True, exist_ok=True)
    mine, held = _try_slots(folder)
    if mine is not None:
        mine.close()
    return held


def held_slots(folder: Path) -> int:
    """How many slots of ``folder`` are held now (for reports and tests)."""
    return len(held_needs(folder))


@contextlib.contextmanager
def compiler_slot(folder: Path, need_gib: float | None = None):
    """Hold one compiler slot of ``folder`` for the ``with`` body (waits until granted)
    for a compile that may need ``need_gib`` [GiB] (default: the per-compile share)."""
    folder.mkdir(parents=True, exist_ok=True)
    need = gib_per_compile() if need_gib is None else need_gib
    waited = False
    while True:
        mine, held = _try_slots(folder)
        if mine is not None and grantable(held, mem_available_gib(), need):
            break
        if mine is not None:
            mine.close()
        if not waited:
            log.info(
                "waiting for a compiler slot (%d compiles running, %.1f GiB needed)",
                len(held),
                need,
            )
            waited = True
        time.sleep(POLL_S)
    try:
        mine.seek(0)
        mine.truncate()
        mine.write(owner_line() + f"{need:.2f}\n")
        mine.flush()
        yield
    finally:
        mine.close()
