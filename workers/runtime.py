"""Settings of a solver process: one BLAS/OpenMP thread, and a heap it keeps.

Both are measured on the first 20 IPOPT iterations of the scenario-1 lift-and-place
(problem (10), 2 cores, IPOPT's timing statistics: ``LOCOMAN_IPOPT_TIMING=1
LOCOMAN_IPOPT_PRINT=3 locoman trajopt scenario1 --sequence ...``):

* **Threads** (``THREAD_ENV``): the numeric libraries CasADi's IPOPT plugin loads
  (its OpenBLAS, MUMPS' OpenMP) read their thread counts when they are first loaded,
  at the first ``nlpsol``. Left alone, a second thread spins beside MUMPS: the same
  wall time for 1.4× the CPU, so W workers on W cores would oversubscribe. With one
  thread per process, W workers use W cores.
* **Heap** (``keep_heap``): MUMPS allocates its factorisation workspace (tens of MB)
  at every factorisation, several per IPOPT iteration. glibc serves blocks that large
  with a fresh ``mmap`` and returns them with ``munmap``, so the kernel zero-fills every
  page again on first touch: 2.4 s of system time in 3.6 s. Without ``mmap`` and
  without trimming the top of the heap, freed workspace is reused: system time
  0.39 → 0.01 s, wall 3.42 → 2.97 s (−13 % per iteration). The price is that a solver
  process keeps its peak heap (0.48 GB for the lift's problem (10)) until it exits.

``configure_solver_process()`` applies both, once, before the first solver is built
(``workers.trajopt`` and ``workers.kinematic`` call it; spawned workers get the thread
variables in their environment from ``workers.pool``). ``LOCOMAN_KEEP_HEAP=0`` leaves
glibc's defaults (for measuring the difference).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import logging
import os

log = logging.getLogger(__name__)

#: BLAS/OpenMP threads per solver process: 1, so W workers use W cores.
THREAD_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
#: glibc ``mallopt`` parameters (malloc.h).
M_TRIM_THRESHOLD, M_TOP_PAD, M_MMAP_MAX = -1, -2, -4
#: Free memory at the top of the heap kept instead of returned to the kernel [bytes].
TRIM_THRESHOLD = 1 << 30
#: Extra heap requested with each ``brk`` [bytes] (fewer, larger heap extensions).
TOP_PAD = 64 << 20

_done = False


def keep_heap() -> bool:
    """Serve large blocks from the heap and keep freed memory (glibc only); True if set."""
    name = ctypes.util.find_library("c")
    if name is None:
        return False
    try:
        libc = ctypes.CDLL(name)
        mallopt = libc.mallopt
    except (OSError, AttributeError):  # not glibc (musl, macOS): nothing to tune
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    ok = mallopt(M_MMAP_MAX, 0) == 1
    ok &= mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD) == 1
    ok &= mallopt(M_TOP_PAD, TOP_PAD) == 1
    return bool(ok)


def configure_solver_process() -> None:
    """One BLAS/OpenMP thread and ``keep_heap``; idempotent, cheap after the first call."""
    global _done
    if _done:
        return
    _done = True
    os.environ.update(THREAD_ENV)
    if os.environ.get("LOCOMAN_KEEP_HEAP", "1") != "0" and not keep_heap():
        log.debug("mallopt unavailable: glibc's default heap settings stay")
