"""The coordinator process: the database lease, a Zenoh router, the scheduler, runs.

Runs are submitted by writing a ``queued`` row in ``runs`` (``submit_run``; the
``locoman submit`` command does exactly that, so it needs the database, not the
network). ``open()`` first takes the database's lease (``coordinator.store.lease``: a second
coordinator on a live lease gets ``LeaseError`` naming the holder, a stale one is taken
over), then requeues every ``leased`` job (its worker is unknown now) and rebuilds the
tree of every ``running`` run, so a coordinator killed mid-run resumes. Queued runs are
picked up every ``pickup_s`` seconds. A run that cannot start or resume (a bad row, a
scenario that no longer loads) is marked ``failed`` with its reason; the others go on.

``owned_only`` (the embedded coordinator of ``locoman run``) holds the same lease but
touches no run except those it ``adopt``-s: it never resumes, picks up or requeues
another run's jobs.
"""

from __future__ import annotations

import logging
import threading
import time
from pathlib import Path

from sqlalchemy import Engine

from locoman.common.clitools import one_line
from locoman.common.errors import LeaseError
from locoman.common.statuses import RunStatus
from locoman.common.transport import DEFAULT_CLUSTER, DEFAULT_ENDPOINT, Keys, open_router
from locoman.coordinator import params, store
from locoman.coordinator.queue.scheduler import DEFAULT_MAX_ATTEMPTS, Scheduler
from locoman.coordinator.store import lease

log = logging.getLogger("locoman.coordinator")


def submit_run(
    engine: Engine,
    scenario: str | Path | params.RunParams,
    iterations: int | None = None,
    depth: int | None = None,
    seed: int | None = None,
    beta: float | None = None,
    use_cache: bool = True,
    simulate: bool = False,
) -> int:
    """Validate everything (``coordinator.params``) and write a ``queued`` run; with
    ``use_cache`` False (``--no-cache``) it neither reads nor writes the result cache, with
    ``simulate`` (``--simulate``) every validated solution is rolled out in MuJoCo."""
    p = (
        scenario
        if isinstance(scenario, params.RunParams)
        else params.run_params(scenario, iterations, depth, seed, beta)
    )
    with engine.begin() as conn:
        return store.insert_run(
            conn,
            scenario=p.scenario.name,
            scenario_text=p.scenario.text,
            iterations=p.iterations,
            depth=p.depth,
            beta=p.beta,
            seed=p.seed,
            use_cache=use_cache,
            simulate=simulate,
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
        db_lease_s: float = lease.DEFAULT_STALE_AFTER_S,
        zenoh_config: str | None = None,
        owned_only: bool = False,
        purpose: str = "locoman coordinator",
    ) -> None:
        self.db, self.listen, self.keys = db, listen, Keys(cluster)
        self.lease_s, self.max_attempts, self.pickup_s = lease_s, max_attempts, pickup_s
        self.db_lease_s, self.zenoh_config = db_lease_s, zenoh_config
        self.owned_only, self.purpose = owned_only, purpose
        self.engine: Engine | None = None
        self.lease: lease.Lease | None = None
        self.session = None
        self.scheduler: Scheduler | None = None
        self._last_pickup = 0.0

    def open(self) -> Coordinator:
        self.engine = store.open_store(self.db)
        self.lease = lease.acquire(
            self.engine, self.purpose, self.db_lease_s, self.listen, self.keys.cluster
        )
        try:
            self._open_rest()
        except BaseException:
            self.close()
            raise
        return self

    def _open_rest(self) -> None:
        self.session = open_router(self.listen, self.zenoh_config)  # a busy port: no change
        if not self.owned_only:
            with self.lease.begin() as conn:
                requeued = store.requeue_all_leased(conn)
            if requeued:
                log.info("requeued %d leased jobs from a previous coordinator", requeued)
        self.scheduler = Scheduler(
            self.engine,
            self.session,
            self.keys,
            lease_s=self.lease_s,
            max_attempts=self.max_attempts,
            begin=self.lease.begin,
        )
        if not self.owned_only:
            with self.engine.begin() as conn:
                running = store.run_ids(conn, (RunStatus.RUNNING,))
            for run_id in running:
                if self.adopt(run_id):
                    log.info("resumed run %d", run_id)
        self.scheduler.start()
        if not self.owned_only:
            self.pickup()

    def adopt(self, run_id: int) -> bool:
        """Start or resume one run; a run that cannot is marked ``failed`` (False)."""
        try:
            with self.engine.begin() as conn:
                params.check_run_row(store.get_run(conn, run_id))
            self.scheduler.add_run(run_id)
            return True
        except LeaseError:
            raise
        except Exception as exc:
            if type(exc).__module__.startswith("sqlalchemy"):
                raise
            reason = f"cannot start: {one_line(exc)}"
            with self.lease.begin() as conn:
                store.fail_run(conn, run_id, reason)
            self.scheduler.runs.pop(run_id, None)
            self.scheduler.finished.append(run_id)
            log.warning("run %d failed: %s", run_id, reason)
            return False

    def pickup(self) -> list[int]:
        """Start every ``queued`` run in the database (not in ``owned_only`` mode)."""
        self._last_pickup = time.monotonic()
        if self.owned_only:
            return []
        with self.engine.begin() as conn:
            queued = store.run_ids(conn, (RunStatus.QUEUED,))
        started = []
        for run_id in queued:
            if self.adopt(run_id):
                log.info("started run %d", run_id)
                started.append(run_id)
        return started

    @property
    def counters(self) -> dict:
        return dict(self.scheduler.stats) if self.scheduler is not None else {}

    def step(self, timeout: float = 0.05) -> None:
        self.lease.heartbeat(self.counters)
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
        if self.lease is not None:
            try:
                if self.scheduler is not None:
                    with self.lease.begin() as conn:
                        self.scheduler.registry.reset(conn)
                self.lease.release(self.counters)
            except Exception as exc:  # lost or unwritable: the next one takes it over
                log.warning("could not release the database lease: %s", one_line(exc))
            self.lease = None
        if self.engine is not None:
            self.engine.dispose()

    def __enter__(self) -> Coordinator:
        return self.open()

    def __exit__(self, *exc: object) -> None:
        self.close()
