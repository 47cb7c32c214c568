"""The pruning audit: candidates, the seeded sample, verdict rows, the FN rate, the CLI."""

from __future__ import annotations

import json
import sqlite3

import pytest
from sqlalchemy import select

from locoman.common.errors import LocomanError
from locoman.common.modes import Mode, is_goal_mode
from locoman.common.results import TrajectoryResult
from locoman.common.statuses import NodeStatus, RunStatus
from locoman.coordinator import reports, store
from locoman.coordinator.owners import audit
from locoman.coordinator.queue.runner import run_embedded
from locoman.coordinator.store.schema import SCHEMA_VERSION, audit_verdicts, metadata
from tests.coordinator.cli.test_cli_errors import _run
from tests.coordinator.conftest import drive, new_run
from tests.coordinator.oldschema import old_file


def finished_run(engine, iterations=200) -> int:
    """A fake-solved scenario-1 search (depth 3), marked ``done``."""
    run = new_run(engine, iterations=iterations)
    drive(engine, run)
    with engine.begin() as conn:
        store.update_run(conn, run.run_id, status=RunStatus.DONE)
    return run.run_id


def result(validated: bool) -> TrajectoryResult:
    return TrajectoryResult(validated, validated, 0.0 if validated else 1.0, 1.0, [0.5], None)


def test_wilson_interval_matches_known_values():
    """0 of 50 gives [0, 0.0713]; 5 of 10 is symmetric about 0.5; n = 0 has none."""
    low, high = audit.wilson(0, 50)
    assert low == 0.0 and high == pytest.approx(0.07135, abs=1e-4)
    low, high = audit.wilson(5, 10)
    assert low == pytest.approx(1 - high) and low == pytest.approx(0.2366, abs=1e-4)
    assert audit.wilson(0, 0) is None


def test_candidates_are_pruned_goal_prefixes_with_a_warm_start(engine):
    """Every candidate is an infeasible node, its last mode a goal mode, its parent with
    configurations; every such node of the run is a candidate."""
    run_id = finished_run(engine)
    run = new_run(engine)  # only for its scenario
    with engine.begin() as conn:
        found = audit.candidates(conn, run_id, run.scenario)
        rows = conn.execute(select(store.nodes).where(store.nodes.c.run_id == run_id)).mappings()
        by_id = {r["id"]: dict(r) for r in rows}
    expected = [
        n["id"]
        for n in by_id.values()
        if n["status"] == NodeStatus.INFEASIBLE
        and is_goal_mode(Mode.parse(n["mode"], run.scenario), run.scenario)
        and by_id[n["parent_id"]]["configurations"] is not None
    ]
    assert [c["id"] for c in found] == sorted(expected) and len(expected) >= 3


def test_the_sample_is_seeded_and_bounded(engine):
    """The same seed samples the same prefixes; N above the candidates takes them all."""
    run_id = finished_run(engine)
    with engine.begin() as conn:
        a = audit.verdicts(conn, audit.start(conn, run_id, 2, seed=7))
        b = audit.verdicts(conn, audit.start(conn, run_id, 2, seed=7))
        everything = audit.start(conn, run_id, 100_000, seed=1)
        whole = audit.summary(conn, everything)
    assert [v["node_id"] for v in a] == [v["node_id"] for v in b] and len(a) == 2
    assert whole["sampled"] == whole["candidates"] and whole["requested"] == 100_000


@pytest.mark.parametrize(
    ("count", "seed", "match"),
    [(0, 0, "--false-negatives must be an integer in 1..100000"), (3, -1, "--seed")],
)
def test_bad_parameters_are_one_line(engine, count, seed, match):
    """A count or seed out of range is one line naming the option and its range."""
    run_id = finished_run(engine, iterations=20)
    with engine.begin() as conn, pytest.raises(LocomanError, match=match) as err:
        audit.start(conn, run_id, count, seed)
    assert "\n" not in str(err.value)


def test_an_unfinished_run_is_refused(engine):
    """Auditing a running run is refused: its tree may still change."""
    run = new_run(engine)
    with engine.begin() as conn, pytest.raises(LocomanError, match="needs a finished run"):
        audit.start(conn, run.run_id, 3)


def test_verdicts_and_the_rate(engine):
    """A validated TO is a false negative, a refused one is pruned rightly, a failed job
    is no verdict; the rate counts answered verdicts; a result lands once."""
    run_id = finished_run(engine)
    with engine.begin() as conn:
        audit_id = audit.start(conn, run_id, 3, seed=0)
        rec = audit.AuditRecorder.load(conn, audit_id)
        jobs = store.active_jobs(conn, audit_id=audit_id)
        assert len(jobs) == 3 and all(j.audit_id == audit_id for j in jobs)
        assert store.active_jobs(conn, run_id) == []  # not the run's own jobs
        assert len(rec.warm_start(jobs[0])) == jobs[0].prefix.count(";") + 1
        rec.to_done(conn, jobs[0], result(True))
        rec.to_done(conn, jobs[0], result(False))  # a duplicate changes nothing
        rec.to_done(conn, jobs[1], result(False))
        assert not rec.finished
        rec.to_failed(conn, jobs[2], "lease expired")
        assert rec.finished
        rec.close(conn)
        s = audit.summary(conn, audit_id)
        rows = {v["job_id"]: v for v in audit.verdicts(conn, audit_id)}
    assert [rows[j.id]["verdict"] for j in jobs] == [
        "false_negative",
        "pruned_rightly",
        "failed",
    ]
    assert (s["audited"], s["false_negatives"], s["failed_jobs"], s["status"]) == (2, 1, 1, "done")
    assert s["false_negative_rate"] == 0.5 and s["interval_95"] == list(audit.wilson(1, 2))


def test_a_stopped_audit_fails_its_open_jobs(engine):
    """``stop`` marks the audit stopped and fails its queued jobs, keeping verdicts."""
    run_id = finished_run(engine)
    with engine.begin() as conn:
        audit_id = audit.start(conn, run_id, 2)
        audit.stop(conn, audit_id, "stopped: KeyboardInterrupt")
        assert store.active_jobs(conn, audit_id=audit_id) == []
        assert audit.summary(conn, audit_id)["status"] == "stopped"
        assert audit.latest_audit(conn, run_id) is None


def test_a_version_3_file_is_upgraded_in_place(tmp_path):
    """A writer lifts a schema-3 file to today's (audit tables, jobs.audit_id and
    jobs.guess_id), rows kept."""
    path = tmp_path / "v3.db"
    old_file(path, 3)
    with pytest.raises(LocomanError, match="schema version 3"):
        store.open_reader(path)  # readers never upgrade
    store.open_store(path).dispose()
    con = sqlite3.connect(path)
    try:
        assert con.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION
        columns = [r[1] for r in con.execute("PRAGMA table_info(jobs)")]
        tables = {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        assert {"audit_id", "guess_id"} <= set(columns) and set(metadata.tables) <= tables
        assert con.execute("SELECT count(*) FROM runs").fetchone()[0] == 1
    finally:
        con.close()


def test_locoman_audit_end_to_end(tmp_path):
    """`locoman audit` with real workers: verdict rows, the rate line, `--json`, and the
    run's own job figures unchanged by the audit's jobs."""
    db = tmp_path / "s.db"
    summary = run_embedded("scenario1", iterations=120, workers=1, db=db, solver="instant")
    engine = store.open_reader(db)
    with engine.connect() as conn:
        before = reports.progress(conn, summary["run_id"])
    out = _run(["audit", "1", "--false-negatives", "4", "--solver", "instant",
                "--workers", "1", "--db", str(db), "--json"])  # fmt: skip
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert doc["audited"] == doc["sampled"] == min(4, doc["candidates"]) > 0
    assert doc["false_negatives"] + doc["pruned_rightly"] == doc["audited"]
    text = _run(["audit", "1", "--false-negatives", "4", "--solver", "instant",
                 "--workers", "1", "--db", str(db)])  # fmt: skip
    assert text.returncode == 0, text.stderr
    assert "false-negative" in text.stdout or "false negatives" in text.stdout
    assert "95 % Wilson interval" in text.stdout
    with engine.connect() as conn:
        after = reports.progress(conn, summary["run_id"])
        latest = audit.latest_audit(conn, summary["run_id"])
        n_rows = len(conn.execute(select(audit_verdicts)).all())
    engine.dispose()
    drop = ("elapsed_s",)
    assert {k: v for k, v in after.items() if k not in drop} == {
        k: v for k, v in before.items() if k not in drop
    }
    assert latest["audit_id"] == 2 and n_rows == 2 * doc["sampled"]


def test_locoman_audit_refuses_bad_input_in_one_line(tmp_path):
    """An unknown run or a count of 0: one line on stderr, exit code 2."""
    db = tmp_path / "e.db"
    store.open_store(db).dispose()
    for args in (
        ["audit", "9", "--false-negatives", "3"],
        ["audit", "1", "--false-negatives", "0"],
    ):
        out = _run([*args, "--db", str(db), "--solver", "instant"])
        assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1, out.stderr
