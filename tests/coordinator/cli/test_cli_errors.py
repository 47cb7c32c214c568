"""Bad input at the CLI: one line on stderr, exit 2, no traceback, the database untouched."""

from __future__ import annotations

import base64
import hashlib
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from locoman.coordinator import store

LOCOMAN = str(Path(sys.executable).with_name("locoman"))
TABLES = ("runs", "nodes", "jobs", "solutions", "lease", "workers")


def _run(args, cwd=None, env=None):
    return subprocess.run(
        [LOCOMAN, *args],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=cwd,
        env={**os.environ, **(env or {})},
    )


def _snapshot(path: Path) -> tuple:
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    if path.suffix != ".db":
        return (digest,)
    engine = store.open_reader(path)
    with engine.connect() as conn:
        counts = {t: conn.exec_driver_sql(f"SELECT count(*) FROM {t}").scalar() for t in TABLES}
        runs = conn.exec_driver_sql("SELECT id, status FROM runs ORDER BY id").all()
    engine.dispose()
    return digest, counts, runs


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    """A database with a finished run (solutions, blobs) and a queued one; a bad scenario."""
    root = tmp_path_factory.mktemp("bad")
    db = root / "x.db"
    out = _run(
        [
            "run",
            "scenario1",
            "--rules",
            "paper",  # solutions within 6 expansions
            "--iterations",
            "6",
            "--workers",
            "1",
            "--solver",
            "instant",
            "--db",
            str(db),
            "--json",
        ]
    )
    assert out.returncode == 0, out.stderr
    assert _run(["submit", "scenario1", "--db", str(db)]).returncode == 0
    text = Path("common/scenarios/scenario1.toml").read_text()
    (root / "lj.toml").write_text(
        re.sub(r"(?m)^locked_joints = .*$", 'locked_joints = ["no_such_joint"]', text)
    )
    (root / "empty").mkdir()
    return root


CASES = {
    "seed -1": ["submit", "scenario1", "--seed", "-1", "--db", "{db}"],
    "huge seed": ["submit", "scenario1", "--seed", "99999999999999999999999", "--db", "{db}"],
    "run seed -1": ["run", "scenario1", "--seed", "-1", "--db", "{db}", "--solver", "instant"],
    "iterations 0": ["submit", "scenario1", "--iterations", "0", "--db", "{db}"],
    "order best": ["submit", "scenario1", "--order", "best", "--db", "{db}"],
    "run expansion wide": ["run", "scenario1", "--expansion", "wide", "--db", "{db}"],
    "lease-kin -1": ["coordinator", "--lease-kin", "-1", "--db", "{db}"],
    "max-attempts 0": ["coordinator", "--max-attempts", "0", "--db", "{db}"],
    "submit missing dir": ["submit", "scenario1", "--db", "/nonexistent/dir/x.db"],
    "run missing dir": ["run", "scenario1", "--db", "/nonexistent/dir/x.db"],
    "coordinator missing dir": ["coordinator", "--db", "/nonexistent/dir/x.db"],
    "status passwd": ["status", "--db", "/etc/passwd"],
    "submit passwd": ["submit", "scenario1", "--db", "/etc/passwd"],
    "coordinator passwd": ["coordinator", "--db", "/etc/passwd"],
    "status dir": ["status", "--db", "{root}/empty"],
    "submit dir": ["submit", "scenario1", "--db", "{root}/empty"],
    "export missing dir": ["export", "1", "/nonexistent/d/x.npz", "--db", "{db}"],
    "locked joint submit": ["submit", "{root}/lj.toml", "--db", "{db}"],
    "locked joint run": ["run", "{root}/lj.toml", "--db", "{db}", "--solver", "instant"],
    "run unknown scenario": ["run", "nosuchscenario", "--db", "{db}"],
    "tls without config": ["coordinator", "--listen", "tls/127.0.0.1:7449", "--db", "{db}"],
    "worker tls without config": ["worker", "--connect", "tls/127.0.0.1:7449"],
    "worker count 0": ["worker", "--count", "0"],
    "query writes": ["query", "DELETE FROM runs", "--db", "{db}"],
    "query pragma sets": ["query", "PRAGMA user_version = 1", "--db", "{db}"],
    "query pragma call sets": ["query", "PRAGMA journal_mode(DELETE)", "--db", "{db}"],
    "query pragma two statements": [
        "query",
        "PRAGMA table_info(runs); DELETE FROM runs",
        "--db",
        "{db}",
    ],
    "query schema of no table": ["query", ".schema nope", "--db", "{db}"],
    "query bad format": ["query", "SELECT 1", "--format", "xml", "--db", "{db}"],
    "families with a limit": ["solutions", "1", "--families", "--limit", "2", "--db", "{db}"],
    "missing database": ["status", "--db", "{root}/nothere.db"],
}


@pytest.mark.parametrize("name", list(CASES))
def test_bad_input_is_one_line_exit_2_and_changes_nothing(world, name):
    """Each bad input exits 2 with one `error:` line, no traceback, and leaves
    the database (row counts and file hash) and /etc/passwd as they were."""
    db = world / "x.db"
    args = [a.format(db=db, root=world) for a in CASES[name]]
    watched = [db, Path("/etc/passwd")]
    before = [_snapshot(p) for p in watched]
    out = _run(args, cwd=world)
    assert out.returncode == 2, (out.stdout, out.stderr)
    assert "Traceback" not in out.stderr and out.stdout == ""
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), out.stderr
    assert [_snapshot(p) for p in watched] == before
    assert not (world / "locoman.db").exists()


def test_scenario_dir_that_does_not_exist_is_an_error(tmp_path):
    """LOCOMAN_SCENARIOS=/nonexistent: `scenario list` exits 2 naming it (not an empty list)."""
    out = _run(["scenario", "list"], env={"LOCOMAN_SCENARIOS": "/nonexistent"})
    assert out.returncode == 2 and out.stderr.strip() == (
        "error: LOCOMAN_SCENARIOS=/nonexistent: no such directory"
    )


def test_run_without_db_and_a_bad_scenario_creates_no_database(tmp_path):
    """`locoman run nosuchscenario` (default --db) does not create ./locoman.db."""
    out = _run(["run", "nosuchscenario"], cwd=tmp_path)
    assert out.returncode == 2 and not (tmp_path / "locoman.db").exists()


def test_query_json_encodes_blobs(world):
    """`query … --json` prints blobs as size + sha256, or base64 with --blobs; valid JSON."""
    db = str(world / "x.db")
    sql = "SELECT id, trajectory FROM solutions WHERE trajectory IS NOT NULL"
    short = json.loads(_run(["query", sql, "--db", db, "--json"]).stdout)
    full = json.loads(_run(["query", sql, "--db", db, "--json", "--blobs"]).stdout)
    assert short and len(short) == len(full)
    for s, f in zip(short, full, strict=True):
        blob = base64.b64decode(f["trajectory"]["base64"])
        assert s["trajectory"] == {"bytes": len(blob), "sha256": hashlib.sha256(blob).hexdigest()}
