"""`locoman trace [RUN] OUT.trace`: a database's recorded answers as a trace file."""

from __future__ import annotations

import subprocess

import pytest

from locoman.common.trace_file import Trace
from tests.workers.test_replay import LOCOMAN, _rows, record, write_trace


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    """A real database holding two recorded instant-solver runs (seeds 0 and 1)."""
    db = record(tmp_path_factory.mktemp("two") / "two.db", iterations=30)
    out = subprocess.run(
        [LOCOMAN, "run", "scenario1", "--solver", "instant", "--iterations", "30"]
        + ["--seed", "1", "--workers", "1", "--db", str(db), "--json"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr
    return db


def _expanded(db, run_id=None) -> list:
    where = "" if run_id is None else f" AND run_id = {run_id}"
    return _rows(
        db,
        "SELECT * FROM nodes WHERE kin_job_id IS NOT NULL AND feasible IS NOT NULL"
        f"{where} ORDER BY id",
    )


def test_one_run_holds_that_runs_answers(two_runs, tmp_path):
    """`locoman trace 2 OUT` records exactly run 2's expanded prefixes and solutions, each
    at its depth, every result marked solver 'replay'."""
    trace = Trace.load(write_trace(two_runs, tmp_path / "r2.trace", "2"))
    nodes = _expanded(two_runs, 2)
    assert set(trace.kin) == {n["prefix"] for n in nodes}
    assert all(trace.kin_depth[n["prefix"]] == n["depth"] for n in nodes)
    sols = _rows(two_runs, "SELECT COUNT(*) AS n FROM solutions WHERE run_id = 2")[0]["n"]
    assert sum(len(r) for r in trace.to.values()) == sols
    results = [*trace.kin.values(), *(r.result for rs in trace.to.values() for r in rs)]
    assert {r.solver for r in results} == {"replay"}
    assert "run 2" in trace.source


def test_every_run_keeps_the_first_recorded_answer(two_runs, tmp_path):
    """Without RUN the trace holds every run's prefixes; a prefix recorded twice keeps
    the answer of its lowest node id (run 1's)."""
    trace = Trace.load(write_trace(two_runs, tmp_path / "all.trace"))
    nodes = _expanded(two_runs)
    assert set(trace.kin) == {n["prefix"] for n in nodes}
    first: dict = {}
    for n in nodes:
        first.setdefault(n["prefix"], n)
    assert any(n["run_id"] == 2 for n in nodes if first[n["prefix"]]["id"] != n["id"])
    for prefix, n in first.items():
        got = trace.kin[prefix]
        assert (got.feasible, got.solve_time_s, got.status) == (
            bool(n["feasible"]),
            n["solve_time_s"],
            n["kin_status"],
        )
    sols = _rows(two_runs, "SELECT COUNT(*) AS n FROM solutions")[0]["n"]
    assert sum(len(r) for r in trace.to.values()) == sols


@pytest.mark.parametrize(
    "argv, says",
    [
        (["9", "{out}"], "unknown run 9"),
        (["one", "{out}"], "RUN 'one': expected a run id"),
        (["1", "2", "{out}"], "expected [RUN] OUT.trace, got 3 arguments"),
        (["{tmp}/x.npz"], "must end in .trace"),
        (["{tmp}/no/x.trace"], "does not exist"),
        (["{out}", "--db", "{tmp}/none.db"], "no database there"),
    ],
)
def test_bad_input_is_a_one_line_error(two_runs, tmp_path, argv, says):
    """An unknown or non-integer run, extra arguments, a wrong suffix, a missing folder
    or database: exit 2, one line naming it, no file written."""
    args = [a.format(out=tmp_path / "o.trace", tmp=tmp_path) for a in argv]
    if "--db" not in args:
        args += ["--db", str(two_runs)]
    out = subprocess.run([LOCOMAN, "trace", *args], capture_output=True, text=True, timeout=120)
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and says in lines[0], lines
    assert not (tmp_path / "o.trace").exists()
