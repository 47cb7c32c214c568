"""Sim jobs on the queue: a run with --simulate rolls every validated solution out, over
real Zenoh on loopback with an in-process worker (the instant solver's fake rollouts)."""

from __future__ import annotations

import json
import threading
from contextlib import contextmanager

from sqlalchemy import select, update
from typer.testing import CliRunner

from locoman.common.errors import SolverError
from locoman.common.statuses import JobKind, JobStatus
from locoman.coordinator import reports, store
from locoman.coordinator.cli import app
from locoman.coordinator.cli.options import run_line
from locoman.coordinator.queue import dispatch
from locoman.coordinator.queue.service import submit_run
from locoman.coordinator.store import cache
from locoman.coordinator.store.schema import simulations
from locoman.viewer.report import render_index
from locoman.workers import fakes
from locoman.workers.service import WorkerConfig, serve
from tests.coordinator.conftest import wait_for

TREE = ("prefix", "status", "visits", "cost_sum", "j_kin", "j_to", "exhausted")


@contextmanager
def worker(c, kind: str = "any", worker_id: str = "w1"):
    """One instant-solver worker in a thread of this process, connected to ``c``."""
    stop = threading.Event()
    config = WorkerConfig(
        connect=c.listen, cluster=c.keys.cluster, kind=kind, solver="instant", worker_id=worker_id
    )
    thread = threading.Thread(target=serve, args=(config, stop), daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join(10)


def _rows(c, table, **where):
    with c.engine.begin() as conn:
        stmt = select(table).where(*(table.c[k] == v for k, v in where.items()))
        return [dict(r) for r in conn.execute(stmt.order_by(table.c.id)).mappings()]


def _tree(c, run_id):
    return [tuple(r[k] for k in TREE) for r in _rows(c, store.nodes, run_id=run_id)]


def _progress(c, run_id):
    with c.engine.begin() as conn:
        return reports.progress(conn, run_id)


def _finish(c, run_id, timeout=60.0):
    wait_for(lambda: run_id in c.scheduler.finished, timeout, step=lambda: c.step(0.05))


def _tree_done_sims_queued(c, run_id, monkeypatch):
    """Step the run while no worker may take a sim job, until its tree is finished: the
    sim jobs are all still queued. Returns them."""
    with monkeypatch.context() as m:
        m.setitem(dispatch.CAN_DO, "any", ("to", "kin"))
        recorder = c.scheduler.runs[run_id]
        wait_for(lambda: recorder.search.finished, 60, step=lambda: c.step(0.05))
        for _ in range(20):  # the tree is finished; the run is not
            c.step(0.02)
            assert run_id not in c.scheduler.finished
    sims = _rows(c, store.jobs, run_id=run_id, kind=JobKind.SIM)
    assert sims and all(j["status"] == JobStatus.QUEUED for j in sims)
    return sims


def test_a_simulating_run_rolls_out_every_validated_solution(coordinator, monkeypatch, tmp_path):
    """--simulate: one sim job per validated solution, leased only after the tree is
    finished here, and the run ends only when every rollout is in; the verdicts land in
    simulations and solutions.executed, and status, solutions and report count them."""
    c = coordinator(db=tmp_path / "sim.db")
    run_id = submit_run(c.engine, "scenario1", iterations=40, seed=2, simulate=True)
    c.pickup()
    with worker(c):
        sims = _tree_done_sims_queued(c, run_id, monkeypatch)
        p = _progress(c, run_id)
        assert p["status"] == "running" and p["sim_pending"] == len(sims) and p["simulated"] == 0
        _finish(c, run_id)
    sols = _rows(c, store.solutions, run_id=run_id)
    validated = [s for s in sols if s["validated"]]
    assert len(validated) >= 2
    sims = _rows(c, store.jobs, run_id=run_id, kind=JobKind.SIM)
    assert sorted(j["solution_id"] for j in sims) == [s["id"] for s in validated]
    assert all(j["status"] == JobStatus.DONE and j["attempts"] == 1 for j in sims)
    by_solution = {r["solution_id"]: r for r in _rows(c, simulations, run_id=run_id)}
    assert set(by_solution) == {s["id"] for s in validated}
    for s in sols:
        sim = by_solution.get(s["id"])
        assert s["executed"] == (None if sim is None else sim["executed"])
    for sim in by_solution.values():
        assert sim["engine"] == fakes.FAKE_ENGINE and sim["trajectory"] is not None
        criteria = json.loads(sim["criteria"])
        assert set(criteria) == set(fakes.FAKE_CRITERIA)
        assert sim["executed"] == all(criteria.values())
        assert sim["first_failure"] == (None if sim["executed"] else
                                        next(k for k, v in criteria.items() if not v))  # fmt: skip
    executed = sum(r["executed"] for r in by_solution.values())

    p = _progress(c, run_id)
    assert (p["simulated"], p["executed"], p["sim_pending"], p["sim_failed"]) == (
        len(validated), executed, 0, 0)  # fmt: skip
    assert f"executed {executed} of {len(validated)} simulated" in run_line(p)
    db = str(tmp_path / "sim.db")
    out = CliRunner().invoke(app, ["status", str(run_id), "--db", db])
    assert out.exit_code == 0 and f"executed {executed} of {len(validated)}" in out.output
    out = CliRunner().invoke(app, ["solutions", str(run_id), "--db", db, "--json"])
    listed = {s["id"]: s for s in json.loads(out.output)}
    for s in sols:
        sim = by_solution.get(s["id"])
        want = "-" if sim is None else ("executed" if sim["executed"] else sim["first_failure"])
        assert listed[s["id"]]["sim"] == want and listed[s["id"]]["executed"] == s["executed"]
    out = CliRunner().invoke(app, ["solutions", str(run_id), "--db", db])
    assert out.exit_code == 0, out.output
    rows = out.output.splitlines()
    lines = {int(line.split()[0][1:]): line for line in rows if line.startswith("  #")}
    for sid, sim in by_solution.items():  # the sim column of the solution's line
        assert f" {sim['first_failure'] or 'executed'} " in lines[sid]
    with c.engine.begin() as conn:
        report = reports.run_report(conn, run_id)
    assert sum(f["simulated"] for f in report["families"]) == len(validated)
    assert sum(f["executed"] for f in report["families"]) == executed
    page = render_index(report, set())
    assert "executed in MuJoCo" in page and f"executed {executed} of {len(validated)}" in page


def test_sim_results_never_touch_the_tree_and_replays_are_simulated(coordinator, monkeypatch):
    """A simulating run whose kin and TO results all come from the result cache grows the
    same tree as the run that paid for them, and each replayed validated solution still
    gets its sim job (never itself answered from the cache)."""
    monkeypatch.setattr(cache, "UNCACHED_SOLVERS", frozenset())  # let the fakes be cached
    c = coordinator()
    plain = submit_run(c.engine, "scenario1", iterations=40, seed=2)
    with worker(c):
        _finish(c, plain)
        replayed = submit_run(c.engine, "scenario1", iterations=40, seed=2, simulate=True)
        _finish(c, replayed)
    assert _tree(c, replayed) == _tree(c, plain)
    p = _progress(c, replayed)
    assert p["cache_hits_to"] == p["solutions"] > 0 and p["cache_hits_kin"] == p["iterations"]
    validated = [s["id"] for s in _rows(c, store.solutions, run_id=replayed) if s["validated"]]
    sims = _rows(c, store.jobs, run_id=replayed, kind=JobKind.SIM)
    assert sorted(j["solution_id"] for j in sims) == validated
    assert all(j["status"] == JobStatus.DONE and not j["cached"] for j in sims)
    assert p["simulated"] == len(validated) and _progress(c, plain)["simulated"] == 0
    with c.engine.begin() as conn:
        kinds = {r[0] for r in conn.execute(select(cache.result_cache.c.kind))}
    assert kinds == {"kin", "to"}


def test_a_failing_sim_job_is_retried_then_recorded_failed(coordinator, monkeypatch):
    """A rollout that raises on the worker is a JobFailed: retried up to --max-attempts,
    then failed for good; its solution stays not simulated, the tree is that of a run
    without --simulate, and the run still ends."""

    def broken(job, worker):
        raise SolverError("MuJoCo went away")

    monkeypatch.setitem(fakes._INSTANT, "sim", broken)
    c = coordinator(max_attempts=2)
    plain = submit_run(c.engine, "scenario1", iterations=40, seed=2)
    with worker(c):
        _finish(c, plain)
        simulated = submit_run(c.engine, "scenario1", iterations=40, seed=2, simulate=True)
        _finish(c, simulated)
    assert _tree(c, simulated) == _tree(c, plain)
    sims = _rows(c, store.jobs, run_id=simulated, kind=JobKind.SIM)
    assert sims and all(j["status"] == JobStatus.FAILED and j["attempts"] == 2 for j in sims)
    assert all("failed after 2 attempts: SolverError: MuJoCo went away" in j["error"]
               for j in sims)  # fmt: skip
    assert not _rows(c, simulations, run_id=simulated)
    assert all(s["executed"] is None for s in _rows(c, store.solutions, run_id=simulated))
    p = _progress(c, simulated)
    assert (p["simulated"], p["sim_failed"], p["sim_pending"]) == (0, len(sims), 0)
    assert c.scheduler.stats["requeued"] >= len(sims)
    with c.engine.begin() as conn:
        assert {s["sim"] for s in reports.list_solutions(conn, simulated) if s["validated"]} == {
            "error"}  # fmt: skip


def test_a_sim_job_without_a_readable_plan_fails_at_once(coordinator, monkeypatch):
    """A sim job whose solution's trajectory does not decode is failed by the coordinator
    without being sent; the other rollouts go on and the run ends."""
    c = coordinator()
    run_id = submit_run(c.engine, "scenario1", iterations=40, seed=2, simulate=True)
    c.pickup()
    with worker(c):
        sims = _tree_done_sims_queued(c, run_id, monkeypatch)
        broken = sims[0]["solution_id"]
        with c.engine.begin() as conn:
            conn.execute(
                update(store.solutions)
                .where(store.solutions.c.id == broken)
                .values(trajectory=b"\x00garbage")
            )
        _finish(c, run_id)
    after = {j["solution_id"]: j for j in _rows(c, store.jobs, run_id=run_id, kind=JobKind.SIM)}
    assert after[broken]["status"] == JobStatus.FAILED and after[broken]["attempts"] == 0
    assert "no readable trajectory" in after[broken]["error"]
    assert all(j["status"] == JobStatus.DONE for s, j in after.items() if s != broken)
    assert _progress(c, run_id)["simulated"] == len(sims) - 1


def test_submit_stores_the_simulate_flag(tmp_path):
    """`locoman submit --simulate` writes runs.simulate; without it the run does not simulate."""
    db = str(tmp_path / "s.db")
    for extra in (["--simulate"], []):
        out = CliRunner().invoke(app, ["submit", "scenario1", "--db", db, *extra])
        assert out.exit_code == 0, out.output
    engine = store.open_reader(db)
    with engine.connect() as conn:
        assert [r.simulate for r in conn.execute(select(store.runs.c.simulate))] == [True, False]
    engine.dispose()


def test_a_restarted_coordinator_resumes_the_queued_sim_jobs(coordinator, monkeypatch, tmp_path):
    """A coordinator stopped with sim jobs still queued: the next one rebuilds the run
    with them open, keeps it running until they are rolled out, then ends it."""
    db = tmp_path / "restart.db"
    c1 = coordinator(db=db)
    run_id = submit_run(c1.engine, "scenario1", iterations=40, seed=2, simulate=True)
    c1.pickup()
    with worker(c1):
        sims = _tree_done_sims_queued(c1, run_id, monkeypatch)
    c1.close()
    c2 = coordinator(db=db)
    recorder = c2.scheduler.runs[run_id]
    assert recorder.search.finished and recorder.sim_pending == len(sims)
    c2.step(0.05)
    assert run_id not in c2.scheduler.finished
    with worker(c2, worker_id="w2"):
        _finish(c2, run_id)
    after = _rows(c2, store.jobs, run_id=run_id, kind=JobKind.SIM)
    assert [j["id"] for j in after] == [j["id"] for j in sims]
    assert all(j["status"] == JobStatus.DONE for j in after)
    assert _progress(c2, run_id)["simulated"] == len(sims)
