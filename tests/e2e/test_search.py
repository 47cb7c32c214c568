"""End to end: real processes, real Zenoh on loopback, a real SQLite file."""

from __future__ import annotations

import importlib.util
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from locoman.common.transport import free_local_endpoint
from locoman.coordinator import reports, store
from locoman.coordinator.queue.runner import run_embedded

LOCOMAN = str(Path(sys.executable).with_name("locoman"))


def _tree(db, run_id):
    engine = store.make_engine(db, readonly=True)
    with engine.connect() as conn:
        rows = store.run_nodes(conn, run_id)
        run = store.get_run(conn, run_id)
        active = store.active_jobs(conn, run_id)
        sols = reports.list_solutions(conn, run_id)
    engine.dispose()
    return rows, run, active, sols


def _invariants(db, run_id):
    rows, run, active, sols = _tree(db, run_id)
    root = next(r for r in rows if r["parent_id"] is None)
    assert root["visits"] == run["iterations_done"]
    for r in rows:
        assert r["visits"] >= sum(k["visits"] for k in rows if k["parent_id"] == r["id"])
    assert active == []
    return rows, run, sols


def test_same_seed_one_worker_same_tree(tmp_path):
    """`locoman run` machinery with one worker and a seed builds the same tree twice."""
    trees = []
    for k in range(2):
        db = tmp_path / f"s{k}.db"
        summary = run_embedded(
            "scenario1", iterations=25, seed=11, workers=1, db=db, solver="instant", timeout_s=60
        )
        rows, _, _ = _invariants(db, summary["run_id"])
        trees.append([(r["prefix"], r["status"], r["visits"], r["cost_sum"]) for r in rows])
    assert trees[0] == trees[1]


def test_cluster_across_processes(tmp_path):
    """coordinator + worker processes + `submit --wait`; then solutions, export, Ctrl-C."""
    db, ep = str(tmp_path / "c.db"), free_local_endpoint()
    common = ["--cluster", "e2e"]
    coord = subprocess.Popen(
        [LOCOMAN, "coordinator", "--db", db, "--listen", ep, *common],
        stderr=subprocess.PIPE,
        text=True,
    )
    workers = subprocess.Popen(
        [LOCOMAN, "worker", "--count", "2", "--connect", ep, "--solver", "instant", *common],
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        out = subprocess.run(
            [LOCOMAN, "submit", "scenario1", "--iterations", "30", "--db", db, "--wait", "--json"],
            capture_output=True,
            text=True,
            timeout=90,
        )
        assert out.returncode == 0, out.stderr
        report = json.loads(out.stdout)
        assert report["status"] == "done" and report["iterations"] == 30
        sols = json.loads(
            subprocess.run(
                [LOCOMAN, "solutions", str(report["run_id"]), "--db", db, "--json"],
                capture_output=True,
                text=True,
                check=True,
            ).stdout
        )
        best = next(s for s in sols if s["validated"])
        npz = tmp_path / "best.npz"
        subprocess.run(
            [LOCOMAN, "export", str(best["id"]), str(npz), "--db", db],
            check=True,
            capture_output=True,
        )
        assert "t" in np.load(npz).files
        bad = subprocess.run(
            [LOCOMAN, "query", "DELETE FROM runs", "--db", db], capture_output=True, text=True
        )
        assert bad.returncode == 2 and "refused" in bad.stderr and bad.stderr.count("\n") == 1
    finally:
        for p in (workers, coord):
            p.send_signal(signal.SIGINT)
        for p in (workers, coord):
            assert p.wait(timeout=20) == 0, p.stderr.read()
    _invariants(db, report["run_id"])


def test_run_command_json(tmp_path):
    """`locoman run --json` (instant solver) exits 0 with every process stopped."""
    db = tmp_path / "r.db"
    out = subprocess.run(
        [
            LOCOMAN,
            "run",
            "scenario1",
            "--iterations",
            "15",
            "--workers",
            "2",
            "--db",
            str(db),
            "--solver",
            "instant",
            "--json",
        ],
        capture_output=True,
        text=True,
        timeout=90,
    )
    assert out.returncode == 0, out.stderr
    summary = json.loads(out.stdout)
    assert summary["iterations"] == 15 and summary["jobs_in_flight"] == 0
    _invariants(db, summary["run_id"])


@pytest.mark.slow
@pytest.mark.skipif(
    importlib.util.find_spec("locoman.workers.kinematic") is None
    or importlib.util.find_spec("locoman.workers.trajopt") is None,
    reason="the real solvers (workers.kinematic, workers.trajopt) do not exist "
    "yet; un-skip when they land",
)
def test_scenario1_with_real_solvers(tmp_path):
    """Scenario 1, small budget, real solvers: invariants hold, converged = validated."""
    db = tmp_path / "real.db"
    summary = run_embedded(
        "scenario1",
        iterations=int(os.environ.get("LOCOMAN_E2E_ITER", 12)),
        workers=os.cpu_count(),
        db=db,
        solver="real",
        timeout_s=900,
    )
    rows, run, sols = _invariants(db, summary["run_id"])
    assert run["status"] in ("done", "exhausted")
    assert any(r["status"] == "feasible" for r in rows)
    assert all(s["valid"] for s in sols if s["validated"])
    time.sleep(0)


def test_status_lists_runs_and_one_run(tmp_path):
    """`locoman status` prints every run (text and JSON) and one run with RUN."""
    db = tmp_path / "st.db"
    summary = run_embedded(
        "scenario1", iterations=5, seed=3, workers=1, db=db, solver="instant", timeout_s=60
    )
    run = str(summary["run_id"])
    for args in (["status"], ["status", "--json"], ["status", run, "--json"]):
        out = subprocess.run(
            [LOCOMAN, *args, "--db", str(db)], capture_output=True, text=True, timeout=60
        )
        assert out.returncode == 0, out.stderr
    assert (
        "iter 5/5"
        in subprocess.run(
            [LOCOMAN, "status", "--db", str(db)], capture_output=True, text=True, timeout=60
        ).stdout
    )
    one = json.loads(out.stdout)
    assert one["run_id"] == summary["run_id"] and one["iterations"] == 5
