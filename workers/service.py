"""The worker process loop: stateless, one job at a time, pull credits over Zenoh.

A worker opens a *client* session to the coordinator's router — retrying with
exponential backoff (0.5 s, doubling, at most 8 s between attempts, each logged) for up
to ``connect_timeout_s`` (default 60 s), then it gives up with ``ConnectError`` — and
declares its liveliness token ``locoman/<c>/workers/<kind>/<id>``, subscribes to its
own key ``locoman/<c>/jobs/<id>`` and sends ``Ready`` (a pull credit with its host, pid
and bad-message count) when idle, repeated every ``READY_PERIOD_S`` while idle. A job
is solved by ``workers.handlers`` and the result, carrying the job's lease token, is
published on ``locoman/<c>/results``. Once connected, Zenoh reconnects by itself to a
restarted coordinator on the same endpoint (the token and subscriber come back with
it); the worker logs when it loses and regains the router. A bad wire message is
counted and logged (rate-limited); nothing on the wire can stop the loop.

Pools (``workers.pool``) use the multiprocessing ``spawn`` method (Zenoh does not
survive ``fork``). ``serve_sessions`` runs several such workers as threads of one process
(``locoman worker --sessions K``), for the test solvers only: a benchmark's hundreds of
sleeping workers without a ~100 MB process each.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import queue
import re
import socket
import threading
import time
import uuid
from dataclasses import dataclass

from locoman.common.errors import ConnectError, DecodeError, ParameterError, TransportError
from locoman.common.messages import Job, Ready, decode
from locoman.common.ratelog import RateLimitedLog
from locoman.common.transport import DEFAULT_CLUSTER, DEFAULT_ENDPOINT, Keys, open_client
from locoman.common.zenoh_config import load_config
from locoman.workers import handlers

log = logging.getLogger("locoman.worker")
READY_PERIOD_S = 1.0
ROUTER_CHECK_S = 2.0
BACKOFF_FIRST_S = 0.5
BACKOFF_MAX_S = 8.0
DEFAULT_CONNECT_TIMEOUT_S = 60.0


@dataclass(frozen=True)
class WorkerConfig:
    """What a worker process needs (picklable for ``spawn``)."""

    connect: str = DEFAULT_ENDPOINT
    cluster: str = DEFAULT_CLUSTER
    kind: str = "any"
    solver: str = "real"
    worker_id: str | None = None
    zenoh_config: str | None = None
    connect_timeout_s: float = DEFAULT_CONNECT_TIMEOUT_S
    log_level: str = "INFO"
    sessions: int = 1


def new_worker_id() -> str:
    host = re.sub(r"[^A-Za-z0-9_.-]", "-", socket.gethostname())[:32] or "host"
    return f"{host}-{os.getpid()}-{uuid.uuid4().hex[:6]}"


def connect(config: WorkerConfig, stop: threading.Event, who: str = "worker"):
    """A client session, retried with backoff; None if ``stop`` was set while waiting."""
    load_config("client", [], [config.connect], config.zenoh_config)  # bad config: no retry
    started = time.monotonic()
    delay, attempt = BACKOFF_FIRST_S, 0
    while not stop.is_set():
        attempt += 1
        try:
            session = open_client(config.connect, config.zenoh_config)
        except TransportError as exc:
            left = config.connect_timeout_s - (time.monotonic() - started)
            if left <= 0:
                raise ConnectError(
                    f"{who} gave up connecting to {config.connect} after {attempt} attempts "
                    f"in {time.monotonic() - started:.0f} s: {exc}"
                ) from None
            wait = min(delay, left)
            log.warning(
                "%s: coordinator at %s not reachable (attempt %d), retrying in %.1f s",
                who,
                config.connect,
                attempt,
                wait,
            )
            stop.wait(wait)
            delay = min(delay * 2, BACKOFF_MAX_S)
            continue
        log.info("%s connected to %s (attempt %d)", who, config.connect, attempt)
        return session
    return None


def serve(config: WorkerConfig, stop: threading.Event | None = None) -> dict:
    """Run one worker until ``stop`` is set (or SIGTERM/SIGINT); returns its counters."""
    stop = stop or threading.Event()
    handler = handlers.resolve(config.solver)
    keys = Keys(config.cluster)
    worker_id = config.worker_id or new_worker_id()
    counters = {"jobs": 0, "failed": 0, "bad_messages": 0}
    session = connect(config, stop, f"worker {worker_id}")
    if session is None:
        return counters
    warn = RateLimitedLog(log)
    inbox: queue.SimpleQueue = queue.SimpleQueue()
    host, pid = socket.gethostname()[:255], os.getpid()

    def ready() -> bytes:
        return Ready(
            worker=worker_id,
            kind=config.kind,
            host=host,
            pid=pid,
            bad_messages=counters["bad_messages"],
        ).encode()

    try:
        sub = session.declare_subscriber(
            keys.jobs_for(worker_id), lambda s: inbox.put(s.payload.to_bytes())
        )
        token = session.liveliness().declare_token(keys.worker_token(config.kind, worker_id))
        last_ready = last_check = 0.0
        connected = True
        while not stop.is_set():
            now = time.monotonic()
            if now - last_check >= ROUTER_CHECK_S:
                last_check = now
                connected = _watch_router(session, connected, worker_id, config.connect)
            if now - last_ready >= READY_PERIOD_S:
                session.put(keys.ready, ready())
                last_ready = now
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
                warn.warn("bad messages", "worker %s dropped a bad message: %s", worker_id, exc)
                continue
            result = handlers.run_job(handler, job, worker_id)
            result = dataclasses.replace(result, token=job.token)
            counters["jobs"] += 1
            counters["failed"] += result.TYPE == "job_failed"
            session.put(keys.results, result.encode())
            session.put(keys.ready, ready())
            last_ready = time.monotonic()
        token.undeclare()
        sub.undeclare()
    finally:
        session.close()
    return counters


def serve_sessions(config: WorkerConfig, stop: threading.Event | None = None) -> dict:
    """Run ``config.sessions`` independent workers in this process, one thread each (own
    worker id, Zenoh session and one job at a time), until ``stop``; summed counters.
    Only the test solvers may share a process (``TEST_SOLVER_PREFIXES``): they sleep,
    while a real solver holds the interpreter."""
    stop = stop or threading.Event()
    if config.sessions <= 1:
        return serve(config, stop)
    check_sessions(config.solver, config.sessions)
    one = dataclasses.replace(config, sessions=1, worker_id=None)
    totals = {"jobs": 0, "failed": 0, "bad_messages": 0}
    errors: list[BaseException] = []
    lock = threading.Lock()

    def run() -> None:
        try:
            counters = serve(one, stop)
        except BaseException as exc:  # one session's failure ends the process's sessions
            errors.append(exc)
            stop.set()
            return
        with lock:
            for k, v in counters.items():
                totals[k] += v

    threads = [threading.Thread(target=run, daemon=True) for _ in range(config.sessions)]
    for t in threads:
        t.start()
    for t in threads:
        while t.is_alive():
            t.join(0.2)
    if errors:
        raise errors[0]
    return totals


TEST_SOLVER_PREFIXES = ("instant", "sleep:", "replay:")


def check_sessions(solver: str, sessions: int) -> None:
    """``ParameterError`` unless ``sessions`` is 1 or the solver is a test solver."""
    if sessions < 1 or (sessions > 1 and not solver.startswith(TEST_SOLVER_PREFIXES)):
        raise ParameterError(
            f"--sessions {sessions}: must be >= 1, and above 1 only with a test solver "
            f"(instant, sleep:S, replay:TRACE), not --solver {solver!r}"
        )


def _watch_router(session, connected: bool, worker_id: str, endpoint: str) -> bool:
    """Log when the router goes away and comes back (Zenoh reconnects by itself)."""
    try:
        now_connected = bool(list(session.info.routers_zid()))
    except Exception:  # a closing session
        return connected
    if connected and not now_connected:
        log.warning("worker %s lost the coordinator at %s; reconnecting", worker_id, endpoint)
    elif now_connected and not connected:
        log.info("worker %s reconnected to %s", worker_id, endpoint)
    return now_connected
