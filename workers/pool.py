"""A pool of worker processes (``spawn``) that respawns a child that dies.

``check()`` looks at every slot: a child that died (a signal, an uncaught exception)
is respawned with a new worker id and the event is logged, at most ``max_restarts``
times per slot within ``window_s`` seconds (default 5 per minute); past that the slot is
given up, logged as an error. A child that exits on purpose is not respawned: exit code
0 (it was stopped) or ``GAVE_UP`` (it could not reach the coordinator within its
connect timeout; respawning would only repeat that). ``serve()`` checks until stopped
or until no slot is left, and returns how it ended.

A child never outlives its pool: it watches its parent (``watch_parent``) and, once the
pool process is gone (SIGKILLed, crashed: the child is re-parented), stops like on
SIGTERM, and exits after ``ORPHAN_GRACE_S`` even if a solve is still running. Without
this the children of a killed ``locoman run`` kept reconnecting to a coordinator that
no longer existed, forever; their open job goes back to the queue when their
liveliness token disappears.
"""

from __future__ import annotations

import collections
import logging
import multiprocessing as mp
import os
import signal
import sys
import threading
import time

from locoman.common.errors import ConnectError, TransportError
from locoman.workers import handlers
from locoman.workers.runtime import THREAD_ENV
from locoman.workers.service import WorkerConfig, check_sessions, serve_sessions

log = logging.getLogger("locoman.worker")

GAVE_UP = 3
CONFIG_ERROR = 2
DEFAULT_MAX_RESTARTS = 5
DEFAULT_WINDOW_S = 60.0
PARENT_CHECK_S = 1.0
"""How often a child looks for its pool process [s]."""
ORPHAN_GRACE_S = 5.0
"""How long an orphaned child may take to stop before it exits regardless [s]."""


def watch_parent(stop: threading.Event, parent: int) -> threading.Thread:
    """A daemon thread that sets ``stop`` once this process's parent is no longer
    ``parent``, then ends the process after ``ORPHAN_GRACE_S`` if it is still running."""

    def run() -> None:
        while not stop.wait(PARENT_CHECK_S):
            if os.getppid() != parent:
                log.warning(
                    "worker process %s: its pool (pid %s) is gone; stopping", os.getpid(), parent
                )
                stop.set()
                time.sleep(ORPHAN_GRACE_S)
                os._exit(1)

    thread = threading.Thread(target=run, name="watch-parent", daemon=True)
    thread.start()
    return thread


def process_main(config: WorkerConfig, parent: int | None = None) -> None:
    """Entry point of a spawned worker process: stop cleanly on SIGTERM/SIGINT, or when
    the pool process ``parent`` is gone."""
    logging.basicConfig(level=config.log_level, format="%(asctime)s %(name)s: %(message)s")
    stop = threading.Event()
    if parent is not None:
        watch_parent(stop, parent)

    def _handler(_signum: int, _frame: object) -> None:
        stop.set()

    signal.signal(signal.SIGTERM, _handler)
    signal.signal(signal.SIGINT, _handler)
    try:
        serve_sessions(config, stop)
    except ConnectError as exc:
        log.error("%s", exc)
        sys.exit(GAVE_UP)
    except TransportError as exc:
        log.error("%s", exc)
        sys.exit(CONFIG_ERROR)


class Pool:
    """``count`` worker processes started with ``spawn`` (each running
    ``config.sessions`` workers); ``stop()`` ends them all."""

    def __init__(
        self,
        config: WorkerConfig,
        count: int | None = None,
        max_restarts: int = DEFAULT_MAX_RESTARTS,
        window_s: float = DEFAULT_WINDOW_S,
    ) -> None:
        handlers.resolve(config.solver)  # fail early on a bad --solver
        check_sessions(config.solver, config.sessions)
        self.config = config
        self.count = count or os.cpu_count() or 1
        self.max_restarts, self.window_s = max_restarts, window_s
        self.processes: list[mp.process.BaseProcess | None] = []
        self.restarts: list[collections.deque] = []
        self.respawned = 0
        self.gave_up = 0
        self._ctx = mp.get_context("spawn")

    def _spawn(self) -> mp.process.BaseProcess:
        # a spawned child starts with these, before it imports numpy or CasADi
        os.environ.update(THREAD_ENV)
        p = self._ctx.Process(target=process_main, args=(self.config, os.getpid()), daemon=True)
        p.start()
        return p

    def start(self) -> Pool:
        for _ in range(self.count):
            self.processes.append(self._spawn())
            self.restarts.append(collections.deque())
        return self

    def alive(self) -> int:
        return sum(p is not None and p.is_alive() for p in self.processes)

    def check(self) -> int:
        """Respawn dead children (bounded), retire those that ended on purpose; alive count."""
        now = time.monotonic()
        for i, p in enumerate(self.processes):
            if p is None or p.exitcode is None:
                continue
            code = p.exitcode
            if code in (0, GAVE_UP, CONFIG_ERROR):
                why = {0: "stopped", GAVE_UP: "gave up connecting", CONFIG_ERROR: "bad config"}
                log.warning("worker process %s exited (%s); not respawned", p.pid, why[code])
                self.gave_up += code == GAVE_UP
                self.processes[i] = None
                continue
            recent = self.restarts[i]
            while recent and now - recent[0] > self.window_s:
                recent.popleft()
            if len(recent) >= self.max_restarts:
                log.error(
                    "worker process %s died (exit code %s) after %d restarts in %.0f s; "
                    "giving up on this slot",
                    p.pid,
                    code,
                    len(recent),
                    self.window_s,
                )
                self.processes[i] = None
                continue
            recent.append(now)
            self.processes[i] = self._spawn()
            self.respawned += 1
            log.warning(
                "worker process %s died (exit code %s); respawned as pid %s "
                "(%d in the last %.0f s)",
                p.pid,
                code,
                self.processes[i].pid,
                len(recent),
                self.window_s,
            )
        return self.alive()

    def serve(self, stop: threading.Event | None = None, period_s: float = 0.5) -> str:
        """Check until ``stop`` is set ("stopped") or no slot is left ("gave up"/"ended")."""
        stop = stop or threading.Event()
        while not stop.wait(period_s):
            self.check()
            if all(p is None for p in self.processes):
                return "gave up" if self.gave_up else "ended"
        return "stopped"

    def stop(self, timeout: float = 5.0) -> None:
        live = [p for p in self.processes if p is not None]
        for p in live:
            if p.is_alive() and p.pid is not None:
                try:
                    os.kill(p.pid, signal.SIGTERM)
                except ProcessLookupError:
                    pass
        deadline = time.monotonic() + timeout
        for p in live:
            p.join(max(0.0, deadline - time.monotonic()))
            if p.is_alive():
                p.kill()
                p.join(1.0)
        self.processes = []

    def __enter__(self) -> Pool:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
