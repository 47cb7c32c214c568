"""The dashboard only reads: its engine refuses writes, serving every route leaves the
file as it was, bad input at its command line is one line and exit 2."""

from __future__ import annotations

import hashlib

import pytest
from sqlalchemy.exc import OperationalError
from typer.testing import CliRunner

from locoman.coordinator import reports, store
from locoman.coordinator.cli import app
from locoman.coordinator.dashboard.server import Dashboard
from tests.coordinator.dashboard.served import dashboard, get, get_json


def _files(directory) -> dict[str, str]:
    return {
        p.name: hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(directory.iterdir())
        if p.is_file()
    }


@pytest.mark.parametrize(
    "sql",
    [
        "UPDATE runs SET status = 'failed'",
        "DELETE FROM solutions",
        "INSERT INTO workers (id, kind, status, joined_at, last_seen) VALUES ('x', 'kin', 'live', 0, 0)",
        "CREATE TABLE t (x INTEGER)",
    ],
)
def test_the_dashboard_engine_cannot_write(two_runs, sql):
    """Every kind of write on the dashboard's connection is refused by SQLite itself."""
    dash = Dashboard(str(two_runs))
    try:
        with dash.engine.connect() as conn:
            with pytest.raises(OperationalError, match="readonly|read-only"):
                conn.exec_driver_sql(sql)
    finally:
        dash.close()


def test_serving_every_route_leaves_the_database_as_it_was(two_runs):
    """The page, its files, the state (every parameter), a playback page and the refused
    requests leave every file of the database's directory byte for byte as it was."""
    before = _files(two_runs.parent)
    engine = store.open_reader(two_runs)
    with engine.connect() as conn:
        sols = reports.list_solutions(conn, 2)
    engine.dispose()
    best = next(s["id"] for s in sols if s["has_trajectory"])
    with dashboard(two_runs) as (_proc, url):
        for path in ("", "static/dashboard.js", "static/dashboard.css"):
            status, body = get(url + path)
            assert status == 200 and body
        status, doc = get_json(url + "api/state?run=1&verdict=failed&a=1&b=2")
        assert status == 200 and doc["run"]["run"]["run_id"] == 1
        assert doc["compare"]["a"]["run_id"] == 1
        assert all(not s["validated"] for s in doc["run"]["solutions"])
        status, page = get(f"{url}solution/{best}")
        assert status == 200 and b"meshcat" in page.lower() and f"#{best}".encode() in page
        assert get_json(url + "api/state?run=9") == (404, {"error": "unknown run 9"})
        status, doc = get_json(url + "api/state?verdict=maybe")
        assert status == 400 and "verdict" in doc["error"]
        assert get(url + "api/state?a=x&b=1")[0] == 400
        assert get(url + "solution/999999")[0] == 404
        for method in ("POST", "PUT", "DELETE"):
            assert get(url + "api/state", method=method)[0] == 405
    assert _files(two_runs.parent) == before


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--db", "{tmp}/none.db"], "error: --db {tmp}/none.db: no database there"),
        (["--db", "{tmp}"], "is a directory"),
        (["--db", "{runs}", "--run", "9"], "error: unknown run 9"),
        (["--db", "{runs}", "--port", "70000"], "error: --port 70000: must be in 0..65535"),
        (["--db", "{runs}", "--host", "no.such.host.invalid"], "error: --host no.such.host"),
    ],
)
def test_bad_dashboard_arguments_are_one_line_and_exit_2(two_runs, tmp_path, args, message):
    """A missing or non-database --db, an unknown --run, a bad port or host: one line, exit 2."""
    args = [a.format(tmp=tmp_path, runs=two_runs) for a in args]
    out = CliRunner().invoke(app, ["dashboard", *args])
    assert out.exit_code == 2 and out.stdout == ""
    assert len(out.stderr.splitlines()) == 1, out.stderr
    assert message.format(tmp=tmp_path) in out.stderr
