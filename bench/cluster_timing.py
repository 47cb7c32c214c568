"""The timed part of a benchmark cluster run, shared by the coordinator and scale benches.

``timed_run`` waits until ``n`` workers have each sent a credit, submits the run, steps
the in-process coordinator until it finishes, and returns the run id with the wall and
coordinator CPU time [s] of the run alone (joining and warming up not counted).
"""

from __future__ import annotations

import time
from collections.abc import Callable


def timed_run(
    coord,
    n: int,
    submit: Callable[[], int],
    step_s: float = 0.05,
    join_timeout_s: float | None = None,
) -> tuple[int, float, float]:
    """(run id, wall [s], coordinator CPU [s]) of the run ``submit()`` queues on ``coord``
    once ``n`` workers are idle; ``RuntimeError`` if they have not joined within
    ``join_timeout_s`` (None: wait as long as it takes)."""
    deadline = None if join_timeout_s is None else time.monotonic() + join_timeout_s
    while sum(w.idle for w in coord.scheduler.workers.values()) < n:
        if deadline is not None and time.monotonic() > deadline:
            raise RuntimeError(f"only {len(coord.scheduler.workers)} of {n} workers joined")
        coord.step(0.05)
    run_id = submit()
    coord.pickup()
    t0, c0 = time.perf_counter(), time.process_time()
    while run_id not in coord.scheduler.finished:
        coord.step(step_s)
    return run_id, time.perf_counter() - t0, time.process_time() - c0
