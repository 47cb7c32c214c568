"""Host-wide compiler slots: at most one gcc per ``GIB_PER_COMPILE`` GiB of free memory.

gcc on a compiled NLP peaks at 3.3–3.7 GiB (resident ``cc1`` of the depth-1 kinematic
NLP at ``-O1``, measured), and several processes of one host may each want a compile
at once. Before a compiler starts, its caller takes one of ``MAX_SLOTS`` slot files in
``<cache>/.gcc-slots/`` with an exclusive ``flock`` (the kernel drops it when the
holder exits, however it exits). A slot is granted when no other slot is held, or
when ``MemAvailable`` is at least ``GIB_PER_COMPILE`` × (the slots held + 1): every
running compile is counted at its full peak on top of what it already uses, so the
rule errs on the side of waiting. Without ``/proc/meminfo`` compiles run one at a
time. ``LOCOMAN_GCC_GIB`` overrides ``GIB_PER_COMPILE``.
"""

from __future__ import annotations

import contextlib
import fcntl
import logging
import os
import time
from pathlib import Path

from locoman.common.hostpid import owner_line

log = logging.getLogger(__name__)

#: Memory one compile may need [GiB]: the measured peak of gcc on the depth-1
#: kinematic NLP (3.67 GiB resident ``cc1``, sampled every second) plus a margin.
GIB_PER_COMPILE = 4.0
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


def grantable(held: int, available_gib: float | None, per_compile_gib: float) -> bool:
    """Whether one more compile may start beside ``held`` running ones."""
    if held == 0:
        return True  # one compile always runs, or nothing would ever be compiled
    if available_gib is None:
        return False
    return available_gib >= per_compile_gib * (held + 1)


def _try_slots(folder: Path):
    """(a free slot's locked file or None, how many slots others hold)."""
    mine, held = None, 0
    for i in range(MAX_SLOTS):
        fh = open(folder / f"slot{i}", "a+")  # noqa: SIM115 (kept open while held)
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            held += 1
            fh.close()
            continue
        if mine is None:
            mine = fh
        else:
            fh.close()  # closing drops the lock
    return mine, held


def held_slots(folder: Path) -> int:
    """How many slots of ``folder`` are held now (for reports and tests)."""
    folder.mkdir(parents=True, exist_ok=True)
    mine, held = _try_slots(folder)
    if mine is not None:
        mine.close()
    return held


@contextlib.contextmanager
def compiler_slot(folder: Path):
    """Hold one compiler slot of ``folder`` for the ``with`` body (waits until granted)."""
    folder.mkdir(parents=True, exist_ok=True)
    per = gib_per_compile()
    waited = False
    while True:
        mine, held = _try_slots(folder)
        if mine is not None and grantable(held, mem_available_gib(), per):
            break
        if mine is not None:
            mine.close()
        if not waited:
            log.info("waiting for a compiler slot (%d compiles running)", held)
            waited = True
        time.sleep(POLL_S)
    try:
        mine.seek(0)
        mine.truncate()
        mine.write(owner_line())
        mine.flush()
        yield
    finally:
        mine.close()
