"""bench/bench_table2.py end to end: instant solver, real Zenoh on loopback, SQLite files."""

from __future__ import annotations

import contextlib
import importlib.util
import io
import json
import statistics
import sys
from pathlib import Path

import pytest
from sqlalchemy import text

from locoman.common.scenario_files import load_scenario
from locoman.coordinator.store.db import open_reader

BENCH = Path(__file__).resolve().parents[2] / "bench"


@pytest.fixture(scope="module")
def table2():
    """The bench script as a module (bench/ on sys.path for its `bench_search` import)."""
    sys.path.insert(0, str(BENCH))
    try:
        spec = importlib.util.spec_from_file_location("bench_table2", BENCH / "bench_table2.py")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        yield module
    finally:
        sys.path.remove(str(BENCH))


def _argv(tmp: Path, *extra: str, iterations: int = 20) -> list[str]:
    return [
        "--solver",
        "instant",
        "--scenario",
        "scenario1",
        "--iterations",
        str(iterations),
        "--workers",
        "1",
        "--db",
        str(tmp),
        "--out",
        str(tmp / "x.json"),
        *extra,
    ]


def _query(db: Path, sql: str) -> list:
    engine = open_reader(db)
    try:
        with engine.connect() as conn:
            return conn.execute(text(sql)).all()
    finally:
        engine.dispose()


@pytest.fixture(scope="module")
def two_seeds(table2, tmp_path_factory):
    """One invocation with two seeds: (tmp folder, its JSON, its stdout)."""
    tmp = tmp_path_factory.mktemp("table2")
    out = _run(table2, _argv(tmp, "--seeds", "2", "--audit", "0"))
    return tmp, json.loads((tmp / "x.json").read_text()), out


def _run(table2, argv: list[str]) -> str:
    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        rc = table2.main(argv)
    assert rc == 0, stderr.getvalue()
    return stdout.getvalue() + stderr.getvalue()


def test_runs_per_seed(two_seeds):
    """Two seeds give two runs, seeds 0 and 1, each spending its 20 expansions."""
    tmp, result, _ = two_seeds
    runs = result["scenarios"]["scenario1"]["runs"]
    assert [r["seed"] for r in runs] == [0, 1]
    assert [r["expansions"] for r in runs] == [20, 20]
    assert [r["iterations_paper"] for r in runs] == [20, 20]
    assert all(r["workers"] == 1 and not r["reused"] for r in runs)
    for seed in (0, 1):
        assert (tmp / f"scenario1-full-seed{seed}.db").is_file()
    assert result["paper"]["scenario1"]["validated"] == {"mean": 26.8, "std": 7.3}


def test_mean_and_std_from_runs(table2, two_seeds):
    """Every row's mean, std and n are those of the per-run values that exist."""
    _, result, _ = two_seeds
    agg = result["scenarios"]["scenario1"]
    for key in [k for k, _ in table2.ROWS] + list(table2.EXTRA):
        values = [r[key] for r in agg["runs"] if r.get(key) is not None]
        assert agg["n"][key] == len(values)
        if values:
            assert agg["mean"][key] == pytest.approx(statistics.fmean(values))
        if len(values) >= 2:
            assert agg["std"][key] == pytest.approx(statistics.stdev(values))
        else:
            assert agg["std"][key] is None
    assert agg["mean"]["false_negative_rate"] is None  # --audit 0


def test_table_has_the_paper_rows(table2, two_seeds):
    """The printed table has Table II's nine rows, the paper's column and the footnotes."""
    _, _, out = two_seeds
    for _, label in table2.ROWS:
        assert label in out
    assert "scenario1 paper" in out and "26.8 ± 7.3" in out
    assert "paper iterations" in out and "families found" in out and "FN audit —" in out


def test_second_invocation_reuses(table2, two_seeds):
    """A second invocation reuses both finished runs: no new run in either file."""
    tmp, first, _ = two_seeds
    out = _run(table2, _argv(tmp, "--seeds", "2", "--audit", "0"))
    assert out.count("reused") >= 2
    second = json.loads((tmp / "x.json").read_text())
    assert all(r["reused"] for r in second["scenarios"]["scenario1"]["runs"])
    for seed, run in enumerate(first["scenarios"]["scenario1"]["runs"]):
        assert _query(tmp / f"scenario1-full-seed{seed}.db", "SELECT id FROM runs") == [
            (run["run_id"],)
        ]
        assert second["scenarios"]["scenario1"]["runs"][seed]["total_s"] == run["total_s"]


def test_widening_uses_a_derived_scenario(table2, tmp_path):
    """--expansion widening writes a scenario copy with that rule, and the run uses it."""
    _run(table2, _argv(tmp_path, "--seeds", "1", "--audit", "0", "--expansion", "widening"))
    derived = (tmp_path / "scenario1-widening.toml").read_text()
    assert 'expansion = "widening"' in derived and 'expansion = "full"' not in derived
    db = tmp_path / "scenario1-widening-seed0.db"
    [(scenario_text,)] = _query(db, "SELECT scenario_text FROM runs")
    assert 'expansion = "widening"' in scenario_text


def test_order_uses_a_derived_scenario(table2, tmp_path):
    """--order object and --goal-only-at-limit true write a copy with those rules, its own
    label and file name; a bad order or a non-boolean goal-only rule is refused."""
    argv = _argv(tmp_path, "--seeds", "1", "--audit", "0", "--expansion", "widening",
                 "--order", "object", "--goal-only-at-limit", "true",
                 iterations=10)  # fmt: skip
    _run(table2, argv)
    derived = (tmp_path / "scenario1-widening-object-goalonly.toml").read_text()
    assert 'order = "object"' in derived and 'expansion = "widening"' in derived
    assert "goal_only_at_limit = true" in derived
    db = tmp_path / "scenario1-widening-object-goalonly-seed0.db"
    [(scenario_text,)] = _query(db, "SELECT scenario_text FROM runs")
    assert 'order = "object"' in scenario_text and "goal_only_at_limit = true" in scenario_text
    for bad in (["--order", "best"], ["--goal-only-at-limit", "yes"]):
        with pytest.raises(SystemExit), contextlib.redirect_stderr(io.StringIO()):
            table2.parse_args(bad)


def test_reuse_only_starts_nothing(table2, two_seeds):
    """--reuse-only tabulates the finished runs there and leaves a missing seed out."""
    tmp, _, _ = two_seeds
    out = _run(table2, [*_argv(tmp, "--seeds", "3", "--audit", "5"), "--reuse-only"])
    doc = json.loads((tmp / "x.json").read_text())["scenarios"]["scenario1"]
    assert [r["seed"] for r in doc["runs"]] == [0, 1] and "left out" in out
    assert not (tmp / "scenario1-full-seed2.db").exists()
    assert all(r["audit"] is None for r in doc["runs"])  # and no audit was started


def test_expansion_per_scenario(table2, tmp_path):
    """`--expansion scenario2=widening` widens scenario 2 only; a bad rule is refused."""
    argv = _argv(tmp_path, "--seeds", "1", "--audit", "0", "--scenario", "scenario2",
                 "--expansion", "scenario2=widening", iterations=10)  # fmt: skip
    _run(table2, argv)
    assert (tmp_path / "scenario1-full-seed0.db").exists()
    [(text2,)] = _query(tmp_path / "scenario2-widening-seed0.db", "SELECT scenario_text FROM runs")
    assert 'expansion = "widening"' in text2
    with pytest.raises(SystemExit), contextlib.redirect_stderr(io.StringIO()):
        table2.parse_args(["--expansion", "scenario2=wide"])


def test_audit_row(table2, tmp_path):
    """--audit fills the false-negative row; a rerun reuses the audit and the run's own
    solver times leave the audit's TO jobs out."""
    # 80 expansions reach depth 2, where pruned goal prefixes have a parent's warm start
    argv = _argv(tmp_path, "--seeds", "1", "--audit", "5", iterations=80)
    _run(table2, argv)
    run = json.loads((tmp_path / "x.json").read_text())["scenarios"]["scenario1"]["runs"][0]
    assert 0 < run["audit"]["audited"] <= 5
    assert run["false_negative_rate"] == run["audit"]["false_negative_rate"]
    pooled = json.loads((tmp_path / "x.json").read_text())["scenarios"]["scenario1"]["fn_pooled"]
    assert pooled["audited"] == run["audit"]["audited"]
    assert pooled["false_negatives"] == run["audit"]["false_negatives"]
    _run(table2, argv)
    again = json.loads((tmp_path / "x.json").read_text())["scenarios"]["scenario1"]["runs"][0]
    assert again["reused"] and again["audit"]["reused"]
    assert again["audit"]["audit_id"] == run["audit"]["audit_id"]
    for key in ("to_total_s", "to_avg_s", "kin_total_s", "kin_avg_s"):
        assert again[key] == pytest.approx(run[key]), key


def test_the_paper_preset_with_one_key_over_it(table2, tmp_path):
    """The shipped file (discovery preset, no rule lines) run with --rules paper and
    --expansion widening gets explicit lines: widening, the paper's order and limit rule."""
    out, label = table2.scenario_source("scenario1", {"expansion": "widening"}, tmp_path, "paper")
    search = load_scenario(out).search
    assert label == "widening" and search.expansion == "widening"
    assert (search.order, search.goal_only_at_limit) == ("random", False)
    same, label = table2.scenario_source("scenario1", {}, tmp_path, "discovery")
    assert same == "scenario1" and label == "widening-stance-goalonly"


def test_simulate_adds_the_executed_row(table2, tmp_path):
    """--simulate runs into its own file, rolls every validated solution out and fills the
    executed figure, row and footnote; a run without it has none."""
    out = _run(table2, _argv(tmp_path, "--seeds", "1", "--audit", "0", "--simulate"))
    db = tmp_path / "scenario1-full-sim-seed0.db"
    [(simulate,)] = _query(db, "SELECT simulate FROM runs")
    [(validated,)] = _query(db, "SELECT count(*) FROM solutions WHERE validated")
    [(executed,)] = _query(db, "SELECT count(*) FROM simulations WHERE executed")
    run = json.loads((tmp_path / "x.json").read_text())["scenarios"]["scenario1"]["runs"][0]
    assert simulate and run["simulated"] == run["validated"] == validated > 0
    assert run["executed"] == executed
    assert "Executed in MuJoCo" in out and f"all seeds {executed} of {validated}" in out
    out = _run(table2, _argv(tmp_path, "--seeds", "1", "--audit", "0"))
    plain = json.loads((tmp_path / "x.json").read_text())["scenarios"]["scenario1"]["runs"][0]
    assert plain["executed"] is None and plain["simulated"] is None
    assert "Executed in MuJoCo" not in out and (tmp_path / "scenario1-full-seed0.db").is_file()
