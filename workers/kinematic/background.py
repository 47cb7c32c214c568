"""A problem-(8) solver that runs interpreted until its compiled form is on disk.

gcc needs ~3 min for the depth-1 NLP, longer than a kinematic job's lease (120 s),
so a worker never compiles inside a job. The first process that needs a missing
cache entry takes a lock file beside it, writes the C code (CasADi, in the calling
thread, a few seconds) and runs gcc in a background thread; meanwhile it and every
other process solve with the interpreted SX solver. Each ``BackgroundSolver.get``
looks at the cache at most every ``CHECK_S`` seconds and switches to the compiled
solver once the entry is complete (the verdicts are the same: the bench agrees on
200 of 200 prefixes). A lock whose holder died, or older than ``LOCK_STALE_S`` (a hung
compile), is taken over; a failed compile leaves the interpreted solver in place.
"""

from __future__ import annotations

import logging
import os
import shutil
import socket
import threading
import time
from pathlib import Path

from locoman.common.scenario import Scenario
from locoman.workers.kinematic.compiled import compiled_depths, entry_folder, finish, load, stage
from locoman.workers.kinematic.nlp import KinematicNLP, build_nlp

log = logging.getLogger(__name__)

#: Seconds between looks at the cache while the compiled solver is missing.
CHECK_S = 5.0
#: A compile lock older than this [s] is taken over even if its holder still runs (a
#: hung compile). gcc needs ~3 min for the depth-1 NLP and over 20 min for depth 2 on a
#: shared core, so the age rule alone must be generous; a holder that died is detected
#: at once (``_holder_dead``).
LOCK_STALE_S = 3 * 3600.0


def _holder_dead(lock: Path) -> bool:
    """Whether the lock names a process of this host that no longer runs."""
    try:
        pid_text, _, host = lock.read_text().strip().partition(" ")
        pid = int(pid_text)
    except (OSError, ValueError):
        return False  # unreadable or an old format: only the age rule applies
    if host != socket.gethostname():
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except PermissionError:
        return False  # it runs, under another user
    return False


def _take_lock(lock: Path) -> bool:
    """Create ``lock`` exclusively (taking over a stale one); True if this process holds it.
    The lock holds ``<pid> <host>``; it is stale once its holder died or it is older
    than ``LOCK_STALE_S``."""
    lock.parent.mkdir(parents=True, exist_ok=True)
    for _ in range(2):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            try:
                fresh = time.time() - lock.stat().st_mtime < LOCK_STALE_S
                if fresh and not _holder_dead(lock):
                    return False
                lock.unlink()
            except FileNotFoundError:
                pass
            continue
        os.write(fd, f"{os.getpid()} {socket.gethostname()}\n".encode())
        os.close(fd)
        return True
    return False


class BackgroundSolver:
    """The solver for (scenario structure, ``depth``, IPOPT ``options``)."""

    def __init__(self, scenario: Scenario, depth: int, options: dict | None = None):
        self.scenario, self.depth, self.options = scenario, depth, options
        self.folder = entry_folder(scenario, depth)
        self.lock = self.folder.with_name(self.folder.name + ".lock")
        self.nlp: KinematicNLP | None = None
        self.compiled = False
        self._waiting = depth <= compiled_depths()
        self._next_check = 0.0
        self._thread: threading.Thread | None = None
        self._failed = False
        if self._waiting and self._try_load():
            return
        self.nlp = build_nlp(scenario, depth, options=options)
        if self._waiting:
            self._start()

    def _try_load(self) -> bool:
        if not (self.folder / "meta.json").exists():
            return False
        try:
            self.nlp = load(self.folder, self.scenario, self.depth, self.options)
        except Exception as exc:  # a corrupt entry: keep the interpreted solver
            log.warning("cached kinematic solver %s unusable (%s)", self.folder, exc)
            self._waiting = False
            return False
        self.compiled, self._waiting = True, False
        return True

    def _start(self) -> None:
        """Stage the C code and start gcc in a thread, if no other process is at it."""
        cc = shutil.which(os.environ.get("CC", "gcc"))
        if cc is None:
            log.warning("no C compiler: the kinematic solver stays interpreted")
            self._waiting = False
            return
        if not _take_lock(self.lock):
            return  # another process compiles; get() picks its entry up
        try:
            tmp = stage(self.nlp, self.folder)
        except Exception as exc:
            self.lock.unlink(missing_ok=True)
            log.warning("staging the kinematic solver failed (%s)", exc)
            self._waiting = False
            return

        def run() -> None:
            try:
                finish(tmp, self.folder, cc)
            except Exception as exc:
                self._failed = True
                log.warning("compiling the kinematic solver failed (%s)", exc)
            finally:
                self.lock.unlink(missing_ok=True)

        log.info("compiling the depth-%d kinematic solver in the background", self.depth)
        self._thread = threading.Thread(target=run, name=f"kin{self.depth}-gcc", daemon=True)
        self._thread.start()

    def get(self) -> KinematicNLP:
        """The compiled solver once it is on disk, else the interpreted one."""
        now = time.monotonic()
        if self._waiting and now >= self._next_check:
            self._next_check = now + CHECK_S
            busy = self._thread is not None and self._thread.is_alive()
            if not busy and not self._try_load():
                if self._failed:
                    self._waiting = False
                elif self._thread is None:
                    self._start()  # unless another process holds a fresh lock
        return self.nlp

    def wait(self, timeout: float | None = None) -> KinematicNLP:
        """Block until this process's own compile ends (benchmarks, tests); then ``get``."""
        if self._thread is not None:
            self._thread.join(timeout)
        self._next_check = 0.0
        return self.get()
