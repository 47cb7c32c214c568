"""What the reading commands print: solutions filtered and compact, query formats and
shortcuts, the schema, a run's search rules, the fake-solver banner, a scene's figures."""

from __future__ import annotations

import csv
import io
import json
import re
import sqlite3
import tomllib

import pytest
from typer.testing import CliRunner

from locoman.common.modes import sequence_label
from locoman.common.results import FAKE_TITLE, failure_reason, fake_banner
from locoman.common.scenario_files import load_scenario, parse_scenario, resolve
from locoman.coordinator import store
from locoman.coordinator.cli import app
from locoman.workers.scenarios import w_jerk
from tests.coordinator.cli.test_cli_errors import _run
from tests.coordinator.conftest import new_run
from tests.coordinator.conftest import select as select_job
from tests.coordinator.fakes import kin_result, to_result

BANNER = "FAKE RESULTS: solver instant"


@pytest.fixture(scope="module")
def fake_run(tmp_path_factory):
    """A finished run of the instant solver (paper rules, 40 iterations): validated and
    failed solutions, each with a trajectory or without."""
    db = tmp_path_factory.mktemp("readouts") / "r.db"
    args = ["run", "scenario1", "--rules", "paper", "--iterations", "40", "--workers", "1"]
    out = _run([*args, "--solver", "instant", "--db", str(db), "--json"])
    assert out.returncode == 0, out.stderr
    return db


def _rows(db, sql: str) -> list[dict]:
    out = _run(["query", sql, "--db", str(db), "--json"])
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def _solution_blocks(stdout: str) -> dict[int, list[str]]:
    """Solution id -> its lines (the ``#ID`` line and the indented lines under it)."""
    blocks: dict[int, list[str]] = {}
    current = None
    for line in stdout.splitlines():
        m = re.match(r"^  #(\d+)\s", line)
        if m:
            current = int(m.group(1))
            blocks[current] = [line]
        elif current is not None and line.startswith("        "):
            blocks[current].append(line)
    return blocks


def test_solutions_failed_shows_why_in_three_lines(fake_run):
    """``solutions --failed``: only the failed ones, each in three lines, the second the
    stored reason (solver status and first failed check)."""
    stored = {
        r["id"]: r
        for r in _rows(fake_run, "SELECT id, status, failures FROM solutions WHERE NOT validated")
    }
    assert stored  # the instant solver fails one in three
    out = _run(["solutions", "1", "--failed", "--db", str(fake_run)])
    assert out.returncode == 0, out.stderr
    blocks = _solution_blocks(out.stdout)
    assert set(blocks) == set(stored)
    for sid, lines in blocks.items():
        reason = failure_reason(stored[sid]["status"], json.loads(stored[sid]["failures"]))
        assert len(lines) == 3 and " failed " in lines[0]
        assert lines[1].strip() == f"why: {reason}"


def test_solutions_validated_limit_and_json(fake_run):
    """``--validated --limit 2``: the two best validated, two lines each; ``--json`` takes
    the same filters; ``--failed --validated`` is every solution."""
    db = str(fake_run)
    everything = json.loads(_run(["solutions", "1", "--json", "--db", db]).stdout)
    best = [s["id"] for s in everything if s["validated"]][:2]
    out = _run(["solutions", "1", "--validated", "--limit", "2", "--db", db])
    blocks = _solution_blocks(out.stdout)
    assert list(blocks) == best and all(len(b) == 2 for b in blocks.values())
    assert f"{len(best)} shown" in out.stdout
    picked = json.loads(_run(["solutions", "1", "--failed", "--json", "--db", db]).stdout)
    assert picked == [s for s in everything if not s["validated"]]
    assert all(s["reason"] for s in picked)
    both = _run(["solutions", "1", "--failed", "--validated", "--db", db])
    assert len(_solution_blocks(both.stdout)) == len(everything)
    n_lines = len(_run(["solutions", "1", "--db", db]).stdout.splitlines())
    assert n_lines <= 5 + 2 * len(everything) + len(picked)


def test_solutions_modes_are_the_reports_short_form(fake_run):
    """Each solution's modes line is ``common.modes.sequence_label`` of its modes, the
    form of the report's table (``c1 left_hand→box_left``), not the raw mode text."""
    db = str(fake_run)
    text = _rows(fake_run, "SELECT scenario_text FROM runs WHERE id = 1")[0]["scenario_text"]
    scenario = parse_scenario(text)
    sols = {s["id"]: s for s in json.loads(_run(["solutions", "1", "--json", "--db", db]).stdout)}
    blocks = _solution_blocks(_run(["solutions", "1", "--db", db]).stdout)
    for sid, lines in blocks.items():
        short = sequence_label(sols[sid]["modes"], scenario)
        assert lines[-1].strip() == short == sols[sid]["sequence"]
        assert "→" in short and "=floor:stick" not in short
    from locoman.viewer.report import sequence_label as report_label

    assert all(report_label(s["modes"], text) == s["sequence"] for s in sols.values())


def test_solutions_and_status_carry_the_fake_banner(fake_run):
    """Results of the instant solver: the banner opens ``solutions``, follows the run in
    ``status``, ``status --json`` says ``fake``; every solution's solver column says it."""
    db = str(fake_run)
    sols = _run(["solutions", "1", "--db", db]).stdout
    assert sols.startswith(BANNER)
    header = next(line for line in sols.splitlines() if line.lstrip().startswith("id "))
    assert "solver" in header.split()
    assert all(" instant " in b[0] for b in _solution_blocks(sols).values())
    status = _run(["status", "1", "--db", db]).stdout.splitlines()
    assert status[0].startswith("run 1 ") and any(BANNER in line for line in status[:3])
    p = json.loads(_run(["status", "1", "--json", "--db", db]).stdout)
    assert p["fake"] is True and p["solvers"] == ["instant"]


def test_the_banner_is_for_test_solvers_only():
    """``fake_banner`` names the instant solver and is None for the real solvers' names."""
    assert fake_banner(["ipopt", "adaptive", "incremental", "rule"]) is None
    assert fake_banner(["instant", "ipopt"]).startswith(BANNER)


def test_report_and_show_mark_fake_results_and_show_the_rules(fake_run, tmp_path):
    """``report``: the banner, FAKE in the page title and the run's search rules;
    ``show``: FAKE in the page title."""
    db = str(fake_run)
    out = _run(["report", "1", "--best", "1", "--out", str(tmp_path / "rep"), "--db", db])
    assert out.returncode == 0, out.stderr
    index = (tmp_path / "rep" / "index.html").read_text()
    assert f'<p class="fake">{BANNER}' in index
    assert f"<title>locoman run 1{FAKE_TITLE}</title>" in index
    assert "search rules paper: expansion full, order random, all of Γ at the limit" in index
    page = tmp_path / "s.html"
    out = _run(["show", "1", "--out", str(page), "--db", db])
    assert out.returncode == 0, out.stderr
    title = re.search(r"<title>([^<]*)</title>", page.read_text()).group(1)
    assert title.startswith("solution #1 (run 1)") and title.endswith(FAKE_TITLE)


def test_status_shows_the_search_rules(fake_run):
    """``status``: the line under the run names its expansion, order and limit rule as
    the run recorded them; ``status --json`` holds them with widening's k and α."""
    db = str(fake_run)
    lines = _run(["status", "1", "--db", db]).stdout.splitlines()
    assert lines[1] == (
        "  rules paper: expansion full, order random, all of Γ at the limit; depth 3, seed 0"
    )
    p = json.loads(_run(["status", "1", "--json", "--db", db]).stdout)
    assert p["search_rules"] == {
        "rules": "paper",
        "expansion": "full",
        "order": "random",
        "goal_only_at_limit": False,
        "widening_k": 1.0,
        "widening_alpha": 0.5,
    }


def test_query_formats(fake_run):
    """``--format table``: a header, a rule, aligned columns, floats to 4 digits;
    ``csv`` and ``tsv`` hold the same full values; ``json`` the rows as objects."""
    db = str(fake_run)
    sql = "SELECT id, j_to, status, solver FROM solutions ORDER BY id"
    rows = _rows(fake_run, sql)
    table = _run(["query", sql, "--format", "table", "--db", db]).stdout.splitlines()
    header, rule, *body = table
    assert header.split() == ["id", "j_to", "status", "solver"]
    assert set(rule.replace(" ", "")) == {"-"} and len(body) == len(rows)
    starts = [m.start() for m in re.finditer(r"-+", rule)]
    for line, row in zip(body, rows, strict=True):
        cells = [line[a : b or None].strip() for a, b in zip(starts, [*starts[1:], 0], strict=True)]
        assert cells == [str(row["id"]), format(row["j_to"], ".4g"), row["status"], row["solver"]]
    as_csv = list(csv.reader(io.StringIO(_run(["query", sql, "-f", "csv", "--db", db]).stdout)))
    as_tsv = [
        r.split("\t") for r in _run(["query", sql, "-f", "tsv", "--db", db]).stdout.split("\n")
    ]
    assert as_csv == as_tsv[: len(as_csv)] and as_csv[0] == ["id", "j_to", "status", "solver"]
    assert [float(r[1]) for r in as_csv[1:]] == [r["j_to"] for r in rows]
    as_json = json.loads(_run(["query", sql, "--format", "json", "--db", db]).stdout)
    assert as_json == rows


def test_query_refuses_a_bad_format(fake_run):
    """``--format xml``: one line naming --format and the valid formats, exit 2."""
    out = _run(["query", "SELECT 1", "--format", "xml", "--db", str(fake_run)])
    assert out.returncode == 2
    assert out.stderr == "error: --format: 'xml'; valid: table, tsv, csv, json\n"


def test_query_reads_pragmas_and_shortcuts(fake_run):
    """``PRAGMA table_info(runs)`` and ``.schema runs`` name the same columns; ``.tables``
    counts each table's rows as ``count(*)`` does."""
    db = str(fake_run)
    info = _rows(fake_run, "PRAGMA table_info(runs)")
    shortcut = _rows(fake_run, ".schema runs")
    assert [r["name"] for r in info] == [r["column"] for r in shortcut]
    assert [r["type"] for r in info] == [r["type"] for r in shortcut]
    tables = {r["table"]: r["rows"] for r in _rows(fake_run, ".tables")}
    with sqlite3.connect(f"file:{db}?mode=ro", uri=True) as conn:
        for name, n in tables.items():
            assert conn.execute(f"SELECT count(*) FROM {name}").fetchone()[0] == n
    assert tables["solutions"] > 0 and set(tables) <= set(store.metadata.tables)


def test_schema_is_the_databases(fake_run):
    """``locoman schema --json``: every table of a database the store wrote, with each
    column's name and type as SQLite's ``PRAGMA table_info`` reports them."""
    out = _run(["schema", "--json"])
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert doc["schema_version"] == store.SCHEMA_VERSION
    with sqlite3.connect(f"file:{fake_run}?mode=ro", uri=True) as conn:
        names = {r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        assert set(doc["tables"]) == names
        for table, columns in doc["tables"].items():
            info = conn.execute(f"PRAGMA table_info({table})").fetchall()
            assert [(c["name"], c["type"]) for c in columns] == [(r[1], r[2]) for r in info]
            assert [c["primary_key"] for c in columns] == [bool(r[5]) for r in info]
    text = _run(["schema", "jobs"]).stdout
    assert "run_id" in text and "-> runs.id" in text and "nodes" not in text.splitlines()
    bad = _run(["schema", "nope"])
    assert bad.returncode == 2 and bad.stderr.startswith("error: no table 'nope'; valid: runs")


@pytest.mark.parametrize("name", ["scenario1", "scenario2"])
def test_scenario_show_prints_box_table_and_goal(name):
    """``scenario show``: the box's size and mass, the table's height and the goal region
    as the file gives them."""
    raw = tomllib.loads(resolve(name).read_text())
    out = _run(["scenario", "show", name])
    assert out.returncode == 0, out.stderr
    text = out.stdout
    box, table = raw["object"], raw["environment"]["table"]
    assert f"{box['mass']:g} kg" in text
    assert " × ".join(f"{v:g}" for v in box["size"]) + " m" in text
    assert f"table: top at {table['size'][2]:g} m" in text
    goal = load_scenario(name).goal
    (x0, x1), (y0, y1) = goal.region_x, goal.region_y
    assert f"x [{x0:g}, {x1:g}] m, y [{y0:g}, {y1:g}] m" in text
    data = json.loads(_run(["scenario", "show", name, "--json"]).stdout)
    assert data["box"]["mass_kg"] == box["mass"] and data["table"]["top_m"] == table["size"][2]


def test_solutions_failed_lists_to_jobs_that_failed_for_good(tmp_path):
    """A TO job that failed for good has no solutions row: ``--failed`` lists it with its
    stored reason and its modes in short form, the header counts it, ``--validated`` not."""
    engine = store.open_store(tmp_path / "lost.db")
    run = new_run(engine, iterations=30)
    lost = []
    while (job := select_job(engine, run)) is not None:
        with engine.begin() as conn:
            assert store.finish_job(conn, job.id, "done", solve_time_s=0.0)
            for to_job in run.kin_done(conn, job, kin_result(job.prefix)):
                if not lost:  # what the scheduler does after the last attempt
                    reason = "failed after 3 attempts: lease expired"
                    assert store.finish_job(conn, to_job.id, "failed", error=reason)
                    run.to_failed(conn, to_job, reason)
                    lost.append(to_job)
                else:
                    assert store.finish_job(conn, to_job.id, "done")
                    run.to_done(conn, to_job, to_result(w_jerk(run.scenario)))
    engine.dispose()
    assert lost
    db = str(tmp_path / "lost.db")
    out = CliRunner().invoke(app, ["solutions", str(run.run_id), "--failed", "--db", db])
    assert out.exit_code == 0, out.output
    lines = out.output.splitlines()
    header = next(line for line in lines if line.startswith(f"run {run.run_id}: "))
    assert header.endswith("; 1 TO jobs failed for good")
    at = lines.index(
        f"  job {lost[0].id} (node {lost[0].node_id}): failed after 3 attempts: lease expired"
    )
    assert lines[at + 1].strip() == sequence_label(lost[0].prefix.split(";"), run.scenario)
    shown = CliRunner().invoke(app, ["solutions", str(run.run_id), "--validated", "--db", db])
    assert f"job {lost[0].id} " not in shown.output
