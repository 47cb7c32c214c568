"""The worker loop and handlers: pull credits, one result per job, failures as JobFailed."""

from __future__ import annotations

import queue
import threading

import pytest

from common.errors import SolverError
from common.messages import Job, JobFailed, KinResult, Ready, decode
from common.modes import initial_mode
from common.scenario_files import load_scenario
from common.transport import Keys, free_local_endpoint, open_router
from workers import handlers
from workers.service import WorkerConfig, serve


def _job(kind="kin", job_id=1):
    sc = load_scenario("scenario1")
    prefix = (
        initial_mode(sc).format()
        + ";"
        + initial_mode(sc).format().replace("left_hand=free", "left_hand=box_left:stick")
    )
    return Job(
        job_id=job_id,
        run_id=1,
        kind=kind,
        attempt=1,
        scenario_name=sc.name,
        scenario_text=sc.text,
        prefix=prefix,
        token="t0k3n",
    )


def test_handler_exception_becomes_job_failed():
    """Any exception in a handler is a JobFailed with a one-line reason."""

    def boom(job, worker):
        raise ValueError("line one\nline two")

    out = handlers.run_job(boom, _job(), "w")
    assert isinstance(out, JobFailed) and out.error == "ValueError: line one"


def test_solver_spec_is_validated():
    """--solver accepts real, instant, sleep:S and names the valid choices otherwise."""
    assert handlers.resolve("sleep:0") is not None
    for bad in ("fast", "sleep:-1", "sleep:x"):
        with pytest.raises(SolverError):
            handlers.resolve(bad)


def test_instant_handler_is_deterministic():
    """The test-only instant solver gives the same pseudo-result for the same prefix."""
    a = handlers.run_job(handlers.resolve("instant"), _job(), "w")
    b = handlers.run_job(handlers.resolve("instant"), _job(), "w")
    assert isinstance(a, KinResult) and a == b


def test_worker_loop_over_loopback():
    """A worker sends Ready, answers a job on its own key with its token, survives a bad message."""
    ep, keys = free_local_endpoint(), Keys("wt")
    router = open_router(ep)
    got: queue.SimpleQueue = queue.SimpleQueue()
    subs = [
        router.declare_subscriber(k, lambda s: got.put(decode(s.payload.to_bytes())))
        for k in (keys.ready, keys.results)
    ]
    stop = threading.Event()
    counters: dict = {}
    thread = threading.Thread(
        target=lambda: counters.update(
            serve(
                WorkerConfig(
                    connect=ep, cluster="wt", kind="kin", solver="instant", worker_id="w1"
                ),
                stop,
            )
        )
    )
    thread.start()
    try:
        first = got.get(timeout=10)
        assert isinstance(first, Ready) and first.worker == "w1" and first.kind == "kin"
        router.put(keys.jobs_for("w1"), b"garbage")
        router.put(keys.jobs_for("w1"), _job(job_id=42).encode())
        while True:
            msg = got.get(timeout=10)
            if not isinstance(msg, Ready):
                break
        assert isinstance(msg, KinResult) and msg.job_id == 42 and msg.worker == "w1"
        assert msg.token == "t0k3n"
    finally:
        stop.set()
        thread.join(10)
        for s in subs:
            s.undeclare()
        router.close()
    assert counters == {"jobs": 1, "failed": 0, "bad_messages": 1}
