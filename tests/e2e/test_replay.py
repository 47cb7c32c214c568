"""A search replayed from a recorded run's trace file: coordinator + two replay workers."""

from __future__ import annotations

import json

from locoman.common.transport import free_local_endpoint
from tests.e2e.cluster import Proc, invariants, locoman
from tests.workers.test_replay import _rows, record, write_trace


def test_replayed_run_completes_with_replay_results(tmp_path):
    """Two replay workers (threads of one `locoman worker --sessions 2` process) answering
    from the trace file `locoman trace` wrote of a recorded run serve a run over real Zenoh: it completes, every node and solution says solver 'replay', the
    nodes the recording holds keep their recorded verdict and J_kin, the result cache
    stays empty and the solutions listing opens with the FAKE banner."""
    rec = record(tmp_path / "rec.db", iterations=40)
    trace = write_trace(rec, tmp_path / "rec.trace", "1")
    db, ep = str(tmp_path / "replayed.db"), free_local_endpoint()
    coord = Proc("coordinator", "--db", db, "--listen", ep, "--cluster", "rp")
    workers = Proc(
        "worker",
        "--count",
        "1",
        "--sessions",
        "2",
        "--connect",
        ep,
        "--cluster",
        "rp",
        "--solver",
        f"replay:{trace},speed=10",
    )
    try:
        coord.wait_line(r"coordinator \w+: db ")
        for _ in range(2):
            workers.wait_line(r"connected to ")
        out = locoman("submit", "scenario1", "--iterations", "40", "--db", db, "--wait", "--json")
        assert out.returncode == 0, out.stderr + workers.stderr
        done = json.loads(out.stdout)
        assert done["status"] == "done"
    finally:
        assert workers.stop() == 0, workers.stderr
        assert coord.stop() == 0, coord.stderr
    run_id = done["run_id"]
    rows = invariants(db, run_id)
    assert len(rows) == 41
    recorded = {
        r["prefix"]: (r["feasible"], r["j_kin"])
        for r in _rows(rec, "SELECT * FROM nodes WHERE kin_job_id IS NOT NULL")
    }
    expanded = [r for r in rows if r["parent_id"] is not None]
    assert {r["solver"] for r in expanded} == {"replay"}
    same = [r for r in expanded if r["prefix"] in recorded]
    assert same, "the replayed search shares no prefix with its recording"
    for r in same:
        assert (r["feasible"], r["j_kin"]) == recorded[r["prefix"]]
    replayed = _rows(tmp_path / "replayed.db", "SELECT solver FROM solutions")
    assert {s["solver"] for s in replayed} <= {"replay"}
    assert _rows(tmp_path / "replayed.db", "SELECT COUNT(*) AS n FROM result_cache")[0]["n"] == 0
    listing = locoman("solutions", str(run_id), "--db", db)
    assert listing.returncode == 0, listing.stderr
    assert "FAKE RESULTS: solver replay" in listing.stdout + listing.stderr
