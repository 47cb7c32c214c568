"""The worker loop and handlers: pull credits, one result per job, failures as JobFailed."""

from __future__ import annotations

import dataclasses
import queue
import threading

import pytest

from locoman.common.errors import SolverError
from locoman.common.messages import (
    MISSING_SCENARIO,
    Job,
    JobFailed,
    KinResult,
    Ready,
    SimResult,
    decode,
)
from locoman.common.modes import initial_mode
from locoman.common.scenario_files import load_scenario, scenario_digest
from locoman.common.transport import Keys, free_local_endpoint, open_router
from locoman.workers import fakes, handlers, scenarios
from locoman.workers.service import WorkerConfig, serve


def _job(kind="kin", job_id=1, with_text=True, text=None):
    sc = load_scenario("scenario1")
    text = sc.text if text is None else text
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
        scenario_digest=scenario_digest(text),
        scenario_name=sc.name,
        scenario_text=text if with_text else None,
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


def test_scenarios_are_parsed_once_per_digest():
    """A worker parses a scenario's text once; later jobs name it by digest only."""
    scenarios.forget()
    before = scenarios.parses
    first = handlers.run_job(handlers.resolve("instant"), _job(job_id=1), "w")
    again = handlers.run_job(handlers.resolve("instant"), _job(job_id=2, with_text=False), "w")
    assert isinstance(first, KinResult) and isinstance(again, KinResult)
    assert scenarios.parses == before + 1


def test_a_missing_digest_is_a_missing_scenario_failure():
    """A digest the worker never got, without text: JobFailed naming MISSING_SCENARIO."""
    scenarios.forget()
    text = load_scenario("scenario1").text + "\n# another digest\n"
    out = handlers.run_job(handlers.resolve("instant"), _job(with_text=False, text=text), "w")
    assert isinstance(out, JobFailed) and out.error.startswith(MISSING_SCENARIO)
    ok = handlers.run_job(handlers.resolve("instant"), _job(text=text), "w")
    assert isinstance(ok, KinResult)


def test_text_must_match_its_digest():
    """Scenario text that does not hash to the job's digest is refused, not cached."""
    scenarios.forget()
    job = dataclasses.replace(_job(), scenario_digest="0" * 64)
    out = handlers.run_job(handlers.resolve("instant"), job, "w")
    assert isinstance(out, JobFailed) and "digest" in out.error


def test_fake_solvers_live_apart_from_the_real_handlers():
    """instant/sleep resolve through workers.fakes; the real handlers module has none."""
    assert handlers.resolve("instant") is fakes.instant
    assert not any(name.startswith("_instant") for name in vars(handlers))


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


def _sim_job(solver_job=None, plan=True):
    """A sim job whose plan is the instant solver's still trajectory of one stage."""
    job = solver_job or _job(kind="to")
    return dataclasses.replace(
        job, kind="sim", plan=fakes.still_trajectory(job, 1) if plan else None
    )


def test_instant_answers_a_sim_job_with_a_fake_verdict():
    """The instant solver answers a sim job with a deterministic SimResult that names its
    fake engine, covers every rollout criterion and returns the plan as the motion."""
    from locoman.workers.simulate.verdict import CRITERIA

    job = _sim_job()
    a = handlers.run_job(handlers.resolve("instant"), job, "w")
    b = handlers.run_job(handlers.resolve("sleep:0"), job, "w")
    assert isinstance(a, SimResult) and a == b
    assert fakes.FAKE_CRITERIA == CRITERIA and set(a.result.criteria) == set(CRITERIA)
    assert a.result.engine == fakes.FAKE_ENGINE and a.result.trajectory == job.plan
    assert a.result.executed == all(a.result.criteria.values())
    assert a.result.executed == (a.result.first_failure == "")


def test_a_sim_job_without_a_plan_fails():
    """A sim job that carries no plan is a JobFailed, for the fake and the real handler."""
    for solver in ("instant", "real"):
        out = handlers.run_job(handlers.resolve(solver), _sim_job(plan=False), "w")
        assert isinstance(out, JobFailed) and "no plan" in out.error, out


def test_the_real_handler_rolls_the_plan_out_in_mujoco():
    """The real sim handler returns MuJoCo's verdict on the wire: plain bools per
    criterion, float figures, the engine's version and the simulated motion."""
    out = handlers.run_job(handlers.resolve("real"), _sim_job(), "w")
    assert isinstance(out, SimResult), out
    r = out.result
    assert r.engine.startswith("mujoco ") and r.wall_time_s > 0
    assert all(type(v) is bool for v in r.criteria.values())
    assert all(type(v) is float for v in r.figures.values()) and "foot_slip" in r.figures
    assert r.executed == (r.first_failure == "") and r.trajectory is not None
    assert decode(out.encode()) == out
