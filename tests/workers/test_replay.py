"""The replay test solver: a recorded run's trace file answers, the seeded draw, bad specs."""

from __future__ import annotations

import json
import sqlite3
import subprocess
import sys
from pathlib import Path

import msgpack
import numpy as np
import pytest

from locoman.common.errors import SolverError
from locoman.common.messages import Job
from locoman.common.results import FAKE_SOLVERS, fake_banner
from locoman.common.scenario_files import load_scenario, scenario_digest
from locoman.common.trace_file import VERSION, Trace
from locoman.workers import handlers, replay

LOCOMAN = str(Path(sys.executable).with_name("locoman"))


def record(path: Path, iterations: int = 60) -> Path:
    """A real recorded run: `locoman run scenario1 --solver instant` into ``path``."""
    out = subprocess.run(
        [LOCOMAN, "run", "scenario1", "--solver", "instant", "--iterations", str(iterations)]
        + ["--workers", "1", "--db", str(path), "--json"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr
    return path


def write_trace(db: Path, out: Path, *run: str) -> Path:
    """The trace file of ``db``: `locoman trace [RUN] OUT.trace --db DB`."""
    done = subprocess.run(
        [LOCOMAN, "trace", *run, str(out), "--db", str(db), "--json"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["file"] == str(out)
    return out


@pytest.fixture(scope="module")
def recorded(tmp_path_factory) -> Path:
    return record(tmp_path_factory.mktemp("rec") / "rec.db")


@pytest.fixture(scope="module")
def traced(recorded) -> Path:
    return write_trace(recorded, recorded.with_name("rec.trace"))


def _rows(db: Path, sql: str) -> list[sqlite3.Row]:
    conn = sqlite3.connect(db)
    conn.row_factory = sqlite3.Row
    try:
        return conn.execute(sql).fetchall()
    finally:
        conn.close()


def _job(kind: str, prefix: str, guess=None) -> Job:
    sc = load_scenario("scenario1")
    return Job(
        job_id=7,
        run_id=1,
        kind=kind,
        attempt=1,
        scenario_digest=scenario_digest(sc.text),
        scenario_name=sc.name,
        scenario_text=sc.text,
        prefix=prefix,
        guess=guess,
    )


def test_recorded_prefix_is_answered_exactly_as_recorded(recorded, traced):
    """Every expanded node and every solution of the recording comes back from its trace
    file field by field (verdict, J_kin, configurations, status, solve time; validated,
    J_TO, trajectory) with solver 'replay'."""
    handler = handlers.resolve(f"replay:{traced},speed=1000")
    nodes = _rows(recorded, "SELECT * FROM nodes WHERE kin_job_id IS NOT NULL")
    sols = _rows(
        recorded,
        "SELECT s.*, n.prefix FROM solutions s JOIN nodes n ON n.id = s.node_id",
    )
    assert len(nodes) > 20 and len(sols) > 0
    trace = replay.load(str(traced))
    for n in nodes:
        res = handler(_job("kin", n["prefix"]), "w").result
        assert res.solver == "replay"
        assert (res.feasible, res.j_kin, res.status) == (
            bool(n["feasible"]),
            n["j_kin"],
            n["kin_status"],
        )
        assert res.solve_time_s == n["solve_time_s"] and res.reason == n["reason"]
        assert len(res.configurations) == (len(n["prefix"].split(";")) if n["feasible"] else 0)
        assert res is trace.kin[n["prefix"]]
    for s in sols:
        res = handler(_job("to", s["prefix"]), "w").result
        assert res.solver == "replay"
        assert (res.validated, res.j_to, res.status, res.solve_time_s) == (
            bool(s["validated"]),
            s["j_to"],
            s["status"],
            s["solve_time_s"],
        )
        assert list(res.durations) == json.loads(s["durations"])
        assert (res.trajectory is None) == (s["trajectory"] is None)
        if res.trajectory is not None:
            assert res.trajectory.modes == tuple(s["prefix"].split(";"))


def test_unseen_prefix_draws_a_recorded_answer_of_its_depth_and_kind(recorded, traced):
    """A prefix the recording never saw gets the recorded answer of the same kind and
    depth chosen by the seeded hash: the same for the same prefix and seed, and a drawn
    trajectory carries the job's own modes."""
    trace = Trace.load(traced)
    root = _rows(recorded, "SELECT prefix FROM nodes WHERE parent_id IS NULL")[0]["prefix"]
    for depth in (1, 2, 3):
        unseen = ";".join([root] * (depth + 1))  # a mode repeated: never a successor
        assert unseen not in trace.kin
        pool = trace.prefixes("kin", depth)
        assert pool
        first = replay.answer_kin(trace, unseen, seed=3)
        assert first is trace.kin[replay.draw(pool, 3, "kin", unseen)]
        assert replay.answer_kin(Trace.load(traced), unseen, seed=3).j_kin == first.j_kin
        assert len(first.configurations) in (0, depth + 1)
    depth = max(trace.to_depth.values())
    unseen = ";".join([root] * (depth + 1))
    drawn = replay.answer_to(trace, unseen, seed=0, retry=False)
    source = trace.to[replay.draw(trace.prefixes("to", depth), 0, "to", unseen)][0].result
    assert (drawn.validated, drawn.j_to, drawn.status) == (
        source.validated,
        source.j_to,
        source.status,
    )
    if drawn.trajectory is not None:
        assert drawn.trajectory.modes == tuple(unseen.split(";"))
        assert np.array_equal(drawn.trajectory.q, source.trajectory.q)


def test_depth_never_recorded_is_a_failure(traced):
    """With nothing recorded at a prefix's depth, kin is infeasible and TO not validated."""
    trace = Trace.load(traced)
    deep = ";".join(["x"] * 9)
    kin = replay.answer_kin(trace, deep, seed=0)
    to = replay.answer_to(trace, deep, seed=0, retry=False)
    assert (kin.feasible, kin.solver) == (False, "replay")
    assert (to.validated, to.j_to, to.trajectory) == (False, 1.0, None)


def test_replay_results_are_fake():
    """'replay' is a test solver: the FAKE banner names it."""
    assert "replay" in FAKE_SOLVERS
    assert "replay" in fake_banner(["ipopt", "replay"])


@pytest.mark.parametrize(
    "spec, says",
    [
        ("replay:{missing}", "no such file"),
        ("replay:{text}", "not a trace file (not msgpack"),
        ("replay:{rec_db}", "not a trace file"),
        ("replay:{cut}", "not a trace file"),
        ("replay:{future}", f"not a trace file (unsupported trace version {VERSION + 1}"),
        ("replay:{empty}", "records no expanded node"),
        ("replay:{rec},speed=0", "speed must be a number > 0"),
        ("replay:{rec},speed=fast", "speed must be a number > 0"),
        ("replay:{rec},seed=-2", "seed must be an integer >= 0"),
        ("replay:{rec},pace=2", "unknown or repeated option 'pace'"),
    ],
)
def test_bad_replay_spec_is_a_one_line_error(tmp_path, recorded, traced, spec, says):
    """`locoman worker --solver replay:…` with a missing file, a file that is not a trace
    file (text, the search database itself, a truncated trace, another version), a trace
    of nothing or a bad option exits 2 with one line naming it."""
    text = tmp_path / "notes.trace"
    text.write_text("\xff not msgpack at all\n" * 100)
    data = traced.read_bytes()
    cut = tmp_path / "cut.trace"
    cut.write_bytes(data[: len(data) // 2])
    future = tmp_path / "future.trace"
    body = msgpack.unpackb(data, raw=False)
    future.write_bytes(msgpack.packb({**body, "v": VERSION + 1}, use_bin_type=True))
    empty = tmp_path / "empty.trace"
    empty.write_bytes(Trace().encode())
    solver = spec.format(
        missing=tmp_path / "none.trace",
        text=text,
        rec_db=recorded,
        cut=cut,
        future=future,
        empty=empty,
        rec=traced,
    )
    with pytest.raises(SolverError, match=says.replace("(", r"\(").replace(")", r"\)")):
        handlers.resolve(solver)
    out = subprocess.run(
        [LOCOMAN, "worker", "--count", "1", "--solver", solver, "--connect-timeout", "0"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and says in lines[0]


def test_bad_replay_spec_is_refused_by_run_before_the_db(tmp_path):
    """`locoman run --solver replay:<missing>` exits 2 and writes no database."""
    db = tmp_path / "new.db"
    out = subprocess.run(
        [LOCOMAN, "run", "scenario1", "--solver", f"replay:{tmp_path / 'x.trace'}"]
        + ["--db", str(db)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 2 and "no such file" in out.stderr, out.stderr
    assert not db.exists()


def test_sessions_need_a_test_solver():
    """`--sessions 2` with the real solver exits 2 naming the rule."""
    out = subprocess.run(
        [LOCOMAN, "worker", "--count", "1", "--sessions", "2", "--connect-timeout", "0"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 2 and "only with a test solver" in out.stderr, out.stderr
