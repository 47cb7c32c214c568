"""The schema version: new files are stamped; older and newer files are refused in one line."""

from __future__ import annotations

import sqlite3

import pytest

from locoman.common.errors import StoreError
from locoman.coordinator import store
from locoman.coordinator.queue.service import Coordinator
from tests.coordinator.cli.test_cli_errors import _run
from tests.coordinator.oldschema import old_file


def _file(path, version: int) -> None:
    """An SQLite file holding a table, stamped ``user_version = version``."""
    con = sqlite3.connect(path)
    con.execute("CREATE TABLE runs (id INTEGER PRIMARY KEY)")
    con.execute(f"PRAGMA user_version = {version}")
    con.commit()
    con.close()


def _content(path) -> tuple:
    con = sqlite3.connect(path)
    try:
        tables = con.execute("SELECT name, sql FROM sqlite_master ORDER BY name").fetchall()
        return tables, con.execute("PRAGMA user_version").fetchone()[0]
    finally:
        con.close()


def test_a_new_database_is_stamped(tmp_path):
    """A fresh file gets PRAGMA user_version = SCHEMA_VERSION and opens again."""
    path = tmp_path / "new.db"
    store.open_store(path).dispose()
    con = sqlite3.connect(path)
    assert con.execute("PRAGMA user_version").fetchone()[0] == store.SCHEMA_VERSION
    con.close()
    store.open_store(path).dispose()
    store.open_reader(path).dispose()


@pytest.mark.parametrize(("version", "age"), [(0, "older"), (store.SCHEMA_VERSION + 1, "newer")])
def test_other_versions_are_refused(tmp_path, version, age):
    """Writers, readers and a coordinator refuse a file of another version, untouched."""
    path = tmp_path / "other.db"
    _file(path, version)
    before = _content(path)
    for opener in (store.open_store, store.open_reader):
        with pytest.raises(StoreError, match=f"schema version {version} is an? {age}") as err:
            opener(path)
        assert "\n" not in str(err.value)
    with pytest.raises(StoreError, match=f"schema version {version}"):
        Coordinator(path, "tcp/127.0.0.1:1").open()
    assert _content(path) == before


def test_the_cli_names_the_version_in_one_line(tmp_path):
    """`locoman coordinator` and `locoman status` on an older file: one line, exit 2."""
    path = tmp_path / "old.db"
    _file(path, 0)
    for args in (["status", "--db", str(path)], ["coordinator", "--db", str(path)]):
        out = _run(args)
        assert out.returncode == 2, out.stderr
        lines = out.stderr.strip().splitlines()
        assert len(lines) == 1 and "schema version 0" in lines[0], out.stderr


def test_a_version_5_file_is_upgraded_in_place(tmp_path):
    """A writer lifts a schema-5 file to 6 (runs.simulate, solutions.executed,
    jobs.solution_id, the simulations table): rows kept, the old run not simulating."""
    path = tmp_path / "v5.db"
    old_file(path, 5)
    with pytest.raises(StoreError, match="schema version 5"):
        store.open_reader(path)  # readers never upgrade
    engine = store.open_store(path)
    try:
        with engine.begin() as conn:
            (run,) = conn.execute(store.runs.select()).mappings().all()
            assert run["simulate"] is False and run["scenario"] == "s"
            sol = dict(run_id=run["id"], node_id=1, job_id=1, validated=True, valid=True)
            store.insert_node(conn, run_id=run["id"], depth=0, mode="m", prefix="m", status="root")
            store.insert_job(conn, run["id"], 1, "to", "m")
            assert store.insert_solution(conn, **sol)
            (row,) = conn.execute(store.solutions.select()).mappings().all()
            assert row["executed"] is None
    finally:
        engine.dispose()
    con = sqlite3.connect(path)
    try:
        assert con.execute("PRAGMA user_version").fetchone()[0] == store.SCHEMA_VERSION == 6
        columns = {t: {r[1] for r in con.execute(f"PRAGMA table_info({t})")} for t in
                   ("runs", "solutions", "jobs", "simulations")}  # fmt: skip
        assert "simulate" in columns["runs"] and "executed" in columns["solutions"]
        assert "solution_id" in columns["jobs"]
        assert {"job_id", "criteria", "figures", "engine", "trajectory"} <= columns["simulations"]
    finally:
        con.close()
    store.open_reader(path).dispose()
