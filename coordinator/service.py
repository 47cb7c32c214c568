"""The coordinator process: a Zenoh router, the store, the scheduler, resumable runs.

Runs are submitted by writing a ``queued`` row in ``runs`` (``submit_run``; the
``locoman submit`` command does exactly that, so it needs the database, not the
network). The coordinator picks queued runs up every ``pickup_s`` seconds. On start it
requeues every ``leased`` job (its worker is unknown now) and rebuilds the tree of
every ``running`` run from the database, so a coordinator killed mid-run resumes.
"""

from __future__ import annotations

import logging
import threading
import time
from pathlib import Path

from sqlalchemy import Engine

from common.errors import StoreError
from common.scenario import load_scenario
from common.transport import DEFAULT_CLUSTER, DEFAULT_ENDPOINT, Keys, open_router
from coordinator import store
from coordinator.scheduler import DEFAULT_MAX_ATTEMPTS, Scheduler

log = logging.getLogger("locoman.coordinator")


def submit_run(
    engine: Engine,
    scenario: str | Path,
    iterations: int | None = None,
    depth: int | None = None,
    seed: int | None = None,
    beta: float | None = None,
) -> int:
    """Validate the scenario and write a ``queued`` run; defaults come from ``[search]``."""
    sc = load_scenario(scenario)
    for name, value in (("iterations", iterations), ("depth", depth)):
        if value is not None and value < 1:
            raise StoreError(f"--{name} must be at least 1, got {value}")
    with engine.begin() as conn:
        return store.insert_run(
            conn,
            scenario=sc.name,
            scenario_text=sc.text,
            iterations=iterations or sc.search.iterations,
            depth=depth or sc.search.depth,
            beta=sc.search.beta if beta is None else beta,
            seed=sc.search.seed if seed is None else seed,
        )


class Coordinator:
    """One coordinator: ``open()``, then ``step()`` in a loop (or ``serve()``), ``close()``."""

    def __init__(
        self,
        db: str | Path | None = None,
        listen: str = DEFAULT_ENDPOINT,
        cluster: str = DEFAULT_CLUSTER,
        lease_s: dict[str, float] | None = None,
        max_attempts: int = DEFAULT_MAX_ATTEMPTS,
        pickup_s: float = 0.5,
    ) -> None:
        self.db, self.listen, self.keys = db, listen, Keys(cluster)
        self.lease_s, self.max_attempts, self.pickup_s = lease_s, max_attempts, pickup_s
        self.engine: Engine | None = None
        self.session = None
        self.scheduler: Scheduler | None = None
        self._last_pickup = 0.0

    def open(self) -> Coordinator:
        self.engine = store.open_store(self.db)
        with self.engine.begin() as conn:
            requeued = store.requeue_all_leased(conn)
        if requeued:
            log.info("requeued %d leased jobs from a previous coordinator", requeued)
        self.session = open_router(self.listen)
        self.scheduler = Scheduler(
            self.engine,
            self.session,
            self.keys,
            lease_s=self.lease_s,
            max_attempts=self.max_attempts,
        )
        with self.engine.begin() as conn:
            running = store.run_ids(conn, ("running",))
        for run_id in running:
            self.scheduler.add_run(run_id)
            log.info("resumed run %d", run_id)
        self.scheduler.start()
        self.pickup()
        return self

    def pickup(self) -> list[int]:
        """Start every ``queued`` run in the database."""
        self._last_pickup = time.monotonic()
        with self.engine.begin() as conn:
            queued = store.run_ids(conn, ("queued",))
        for run_id in queued:
            self.scheduler.add_run(run_id)
            log.info("started run %d", run_id)
        return queued

    def step(self, timeout: float = 0.05) -> None:
        if time.monotonic() - self._last_pickup >= self.pickup_s:
            self.pickup()
        self.scheduler.poll(timeout)

    def serve(self, stop: threading.Event | None = None) -> None:
        """Run until ``stop`` is set (or Ctrl-C in the caller)."""
        stop = stop or threading.Event()
        while not stop.is_set():
            self.step(0.05)

    def close(self) -> None:
        if self.scheduler is not None:
            self.scheduler.stop()
        if self.session is not None:
            try:
                self.session.close()
            except Exception:  # already closed
                pass
            self.session = None
        if self.engine is not None:
            self.engine.dispose()

    def __enter__(self) -> Coordinator:
        return self.open()

    def __exit__(self, *exc: object) -> None:
        self.close()
