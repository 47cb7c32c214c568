"""``locoman compare`` and its one comparison function, on real database files."""

from __future__ import annotations

import dataclasses
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from locoman.common.errors import LocomanError
from locoman.coordinator import reports, store
from locoman.coordinator.cli import app
from locoman.coordinator.dashboard.compare import ROWS, RunRef, RunSummary, compare_refs

LOCOMAN = str(Path(sys.executable).with_name("locoman"))


def _locoman(*args: str):
    return subprocess.run([LOCOMAN, *args], capture_output=True, text=True, timeout=120)


def test_run_refs_parse_a_run_or_a_database_and_a_run():
    """``RUN`` names a run of --db, ``DB:RUN`` one of another file; anything else is refused."""
    assert RunRef.parse("3", "x.db") == RunRef("x.db", 3)
    assert RunRef.parse("runs/b.db:12", "x.db") == RunRef("runs/b.db", 12)
    assert RunRef.parse("sqlite:///b.db:2", "x.db") == RunRef("sqlite:///b.db", 2)
    for bad in ("", "a", "b.db", "b.db:", ":3", "-1", "b.db:x"):
        with pytest.raises(LocomanError, match="not a run"):
            RunRef.parse(bad, "x.db")


def test_comparison_rows_are_each_runs_figures(two_runs):
    """Every row holds the two runs' own figures: rules, counts, and one row per family of
    either run with its validated count (0 where the run has none)."""
    c = compare_refs(RunRef(str(two_runs), 1), RunRef(str(two_runs), 2))
    rows = {r.key: r for r in c.rows}
    assert [r.key for r in c.rows[: len(ROWS)]] == [k for k, _ in ROWS]
    assert (rows["rules"].a, rows["rules"].b) == ("paper", "discovery")
    assert (rows["expansion"].a, rows["expansion"].b) == ("full", "widening")
    engine = store.open_reader(two_runs)
    with engine.connect() as conn:
        for run_id, side in ((1, "a"), (2, "b")):
            p = reports.progress(conn, run_id)
            families = reports.family_counts(conn, run_id)
            assert getattr(rows["validated"], side) == p["validated"]
            assert getattr(rows["to_solves"], side) == p["solutions"]
            assert getattr(rows["pruned"], side) == p["pruned"]
            assert getattr(rows["families"], side) == len(families)
            for key, row in rows.items():
                if key.startswith("family: "):
                    assert getattr(row, side) == families.get(key[len("family: ") :], 0)
    engine.dispose()
    assert c.a.first_solution_s is not None and c.a.first_solution_s >= 0


def test_compare_json_is_both_summaries_and_the_rows(two_runs):
    """``compare --json`` prints {a, b, rows}: the two summaries (every field) and rows of
    key, label, a, b, equal to the library's comparison."""
    out = _locoman("compare", "1", "2", "--db", str(two_runs), "--json")
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert set(doc) == {"a", "b", "rows"}
    fields = {f.name for f in dataclasses.fields(RunSummary)}
    assert set(doc["a"]) == set(doc["b"]) == fields
    assert {"rules", "expansion", "order", "goal_only_at_limit", "validated", "to_solves"} <= fields
    assert {"first_solution_s", "families", "to_median_s", "kin_median_s"} <= fields
    assert all(set(r) == {"key", "label", "a", "b"} for r in doc["rows"])
    lib = compare_refs(RunRef(str(two_runs), 1), RunRef(str(two_runs), 2)).to_json()
    assert doc["rows"] == json.loads(json.dumps(lib["rows"]))
    assert (doc["a"]["run_id"], doc["b"]["run_id"]) == (1, 2)


def test_compare_table_and_across_two_files(two_runs, tmp_path):
    """The table has a line per row; ``DB:RUN`` compares runs of two database files."""
    other = tmp_path / "other.db"
    shutil.copy(two_runs, other)
    out = _locoman("compare", "1", f"{other}:2", "--db", str(two_runs))
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert str(other) in lines[0] and str(two_runs) in lines[0]
    rules = next(line for line in lines if line.startswith("rules"))
    assert rules.split()[1:] == ["paper", "discovery"]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["1", "9"], "error: unknown run 9"),
        (["1", "x"], "error: 'x': not a run"),
        (["1", "2", "--db", "{tmp}/none.db"], "error: --db {tmp}/none.db: no database there"),
        (["1", "{tmp}:2"], "is a directory"),
    ],
)
def test_bad_run_or_database_is_one_line_and_exit_2(two_runs, tmp_path, args, message):
    """An unknown run, a bad run reference or a bad database: one error line, exit 2."""
    args = [a.format(tmp=tmp_path) for a in args]
    if "--db" not in args:
        args += ["--db", str(two_runs)]
    out = CliRunner().invoke(app, ["compare", *args])
    assert out.exit_code == 2 and out.stdout == ""
    assert len(out.stderr.splitlines()) == 1, out.stderr
    assert message.format(tmp=tmp_path) in out.stderr
