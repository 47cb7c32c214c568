"""The worker process loop: stateless, one job at a time, pull credits over Zenoh.

A worker opens a *client* session to the coordinator's router, declares its
liveliness token ``locoman/<c>/workers/<kind>/<id>``, subscribes to its own key
``locoman/<c>/jobs/<id>`` and sends ``Ready`` (a pull credit) when idle, repeated every
``READY_PERIOD_S`` while idle. A job is solved by ``workers.handlers`` and the result
published on ``locoman/<c>/results``. A bad wire message is logged and counted.

Pools use the multiprocessing ``spawn`` method (Zenoh does not survive ``fork``).
"""

from __future__ import annotations

import logging
import multiprocessing as mp
import os
import queue
import re
import signal
import socket
import threading
import time
import uuid
from dataclasses import dataclass

from common.errors import DecodeError
from common.messages import Job, Ready, decode
from common.transport import DEFAULT_CLUSTER, DEFAULT_ENDPOINT, Keys, open_client
from workers import handlers

log = logging.getLogger("locoman.worker")
READY_PERIOD_S = 1.0


@dataclass(frozen=True)
class WorkerConfig:
    """What a worker process needs (picklable for ``spawn``)."""

    connect: str = DEFAULT_ENDPOINT
    cluster: str = DEFAULT_CLUSTER
    kind: str = "any"
    solver: str = "real"
    worker_id: str | None = None


def new_worker_id() -> str:
    host = re.sub(r"[^A-Za-z0-9_.-]", "-", socket.gethostname())[:32] or "host"
    return f"{host}-{os.getpid()}-{uuid.uuid4().hex[:6]}"


def serve(config: WorkerConfig, stop: threading.Event | None = None) -> dict:
    """Run one worker until ``stop`` is set (or SIGTERM/SIGINT); returns its counters."""
    stop = stop or threading.Event()
    handler = handlers.resolve(config.solver)
    keys = Keys(config.cluster)
    worker_id = config.worker_id or new_worker_id()
    counters = {"jobs": 0, "failed": 0, "bad_messages": 0}
    session = open_client(config.connect)
    inbox: queue.SimpleQueue = queue.SimpleQueue()
    try:
        sub = session.declare_subscriber(
            keys.jobs_for(worker_id), lambda s: inbox.put(s.payload.to_bytes())
        )
        token = session.liveliness().declare_token(keys.worker_token(config.kind, worker_id))
        ready = Ready(worker=worker_id, kind=config.kind).encode()
        last_ready = 0.0
        while not stop.is_set():
            if time.monotonic() - last_ready >= READY_PERIOD_S:
                session.put(keys.ready, ready)
                last_ready = time.monotonic()
            try:
                raw = inbox.get(timeout=0.1)
            except queue.Empty:
                continue
            try:
                job = decode(raw)
                if not isinstance(job, Job):
                    raise DecodeError(f"expected a job message, got {job.TYPE}")
            except DecodeError as exc:
                counters["bad_messages"] += 1
                log.warning("worker %s dropped a bad message: %s", worker_id, exc)
                continue
            result = handlers.run_job(handler, job, worker_id)
            counters["jobs"] += 1
            counters["failed"] += result.TYPE == "job_failed"
            session.put(keys.results, result.encode())
            session.put(keys.ready, ready)
            last_ready = time.monotonic()
        token.undeclare()
        sub.undeclare()
    finally:
        session.close()
    return counters


def _install_stop_signals(stop: threading.Event) -> None:
    def _handler(_signum: int, _frame: object) -> None:
        stop.set()

    signal.signal(signal.SIGTERM, _handler)
    signal.signal(signal.SIGINT, _handler)


def process_main(config: WorkerConfig) -> None:
    """Entry point of a spawned worker process: stop cleanly on SIGTERM/SIGINT."""
    logging.basicConfig(level=logging.WARNING, format="%(name)s: %(message)s")
    stop = threading.Event()
    _install_stop_signals(stop)
    serve(config, stop)


class Pool:
    """``count`` worker processes started with ``spawn``; ``stop()`` ends them all."""

    def __init__(self, config: WorkerConfig, count: int | None = None) -> None:
        handlers.resolve(config.solver)  # fail early on a bad --solver
        self.config = config
        self.count = count or os.cpu_count() or 1
        self.processes: list[mp.process.BaseProcess] = []

    def start(self) -> Pool:
        ctx = mp.get_context("spawn")
        for _ in range(self.count):
            p = ctx.Process(target=process_main, args=(self.config,), daemon=True)
            p.start()
            self.processes.append(p)
        return self

    def alive(self) -> int:
        return sum(p.is_alive() for p in self.processes)

    def stop(self, timeout: float = 5.0) -> None:
        for p in self.processes:
            if p.is_alive() and p.pid is not None:
                try:
                    os.kill(p.pid, signal.SIGTERM)
                except ProcessLookupError:
                    pass
        deadline = time.monotonic() + timeout
        for p in self.processes:
            p.join(max(0.0, deadline - time.monotonic()))
            if p.is_alive():
                p.kill()
                p.join(1.0)
        self.processes = []

    def __enter__(self) -> Pool:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
