"""A problem-(8) solver that runs interpreted until its compiled form is on disk.

gcc needs ~3 min for the depth-1 NLP, longer than a kinematic job's lease (120 s)
and than most processes that need it (``locoman kin``, a short ``locoman run``), so
no process compiles inside a job. The first process that needs a missing cache entry
starts its compile as a detached process (``compile_entry.request``: at most one per
entry and host, holding the entry's lock until the entry is installed, whether or not
its caller still runs); meanwhile it and every other process solve with the
interpreted SX solver. Each ``BackgroundSolver.get`` looks at the cache at most every
``CHECK_S`` seconds and switches to the compiled solver once the entry is complete
(the verdicts are the same: the bench agrees on 200 of 200 prefixes). A compile
that was killed is started again by the next look; one that failed leaves the
interpreted solver in place.
"""

from __future__ import annotations

import logging
import os
import shutil
import time

from locoman.common.scenario import Scenario
from locoman.workers.kinematic.compile_entry import is_compiling, kin_spec, request
from locoman.workers.kinematic.compiled import compiled_depths, load
from locoman.workers.kinematic.nlp import KinematicNLP, build_nlp

log = logging.getLogger(__name__)

#: Seconds between looks at the cache while the compiled solver is missing.
CHECK_S = 5.0


class BackgroundSolver:
    """The solver for (scenario structure, ``depth``, IPOPT ``options``)."""

    def __init__(self, scenario: Scenario, depth: int, options: dict | None = None):
        self.scenario, self.depth, self.options = scenario, depth, options
        self.spec = kin_spec(scenario, depth)
        self.folder, self.lock = self.spec.folder, self.spec.lock
        self.nlp: KinematicNLP | None = None
        self.compiled = False
        self._waiting = depth <= compiled_depths()
        self._next_check = 0.0
        self.process = None  # the compile this process started, if any
        if self._waiting and self._try_load():
            return
        self.nlp = build_nlp(scenario, depth, options=options)
        if self._waiting:
            self._start()

    def _try_load(self) -> bool:
        if not self.spec.done():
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
        """Start the detached compile, unless it failed before or another process is at it."""
        if self.spec.failed.exists():
            log.warning(
                "the depth-%d kinematic solver failed to compile (%s); it stays interpreted "
                "(locoman compile retries)",
                self.depth,
                self.spec.failed,
            )
            self._waiting = False
            return
        if shutil.which(os.environ.get("CC", "gcc")) is None:
            log.warning("no C compiler: the kinematic solver stays interpreted")
            self._waiting = False
            return
        try:
            self.process = request(self.spec) or self.process
        except OSError as exc:  # the cache is not writable, no process can be started
            log.warning("the kinematic solver stays interpreted: no compile (%s)", exc)
            self._waiting = False

    def get(self) -> KinematicNLP:
        """The compiled solver once it is on disk, else the interpreted one."""
        now = time.monotonic()
        if self._waiting and now >= self._next_check:
            self._next_check = now + CHECK_S
            if self.process is not None and self.process.poll() is not None:
                self.process = None  # reaped
            if not self._try_load() and self._waiting and not is_compiling(self.spec):
                self._start()  # the compile ended without an entry: failed or killed
        return self.nlp

    def wait(self, timeout: float | None = None) -> KinematicNLP:
        """Block until no process compiles the entry (benchmarks, tests); then ``get``."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while self._waiting and is_compiling(self.spec):
            if deadline is not None and time.monotonic() >= deadline:
                break
            time.sleep(0.2)
        self._next_check = 0.0
        return self.get()
