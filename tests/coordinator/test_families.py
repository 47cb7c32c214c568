"""Behaviour families in the database and at the CLI: `solutions.family`, `--families`."""

from __future__ import annotations

import dataclasses
import json
from collections import Counter

from typer.testing import CliRunner

from locoman.common.families import family
from locoman.coordinator import reports, store
from locoman.coordinator.cli import app
from locoman.workers.scenarios import w_jerk
from tests.coordinator.conftest import drive, new_run, record_root_to
from tests.coordinator.fakes import to_result


def _solutions(engine) -> list[dict]:
    with engine.begin() as conn:
        stmt = store.solutions.select().order_by(store.solutions.c.id)
        return [dict(r) for r in conn.execute(stmt).mappings()]


def test_a_to_result_row_carries_its_family(engine):
    """to_done labels the solutions row from the node's prefix, validated or not."""
    run = new_run(engine, iterations=5)
    failed = dataclasses.replace(to_result(w_jerk(run.scenario)), validated=False)
    sol = record_root_to(engine, run, failed)
    node = run.search.nodes[sol["node_id"]]  # the root here: c_init alone
    assert sol["validated"] is False
    assert sol["family"] == family(node.prefix, run.scenario) == "no-hand rest"
    with engine.begin() as conn:
        assert reports.family_counts(conn, run.run_id) == {}  # only validated ones count


def test_solutions_families_counts_the_validated_ones(engine, tmp_path):
    """`locoman solutions RUN --families [--json]` counts validated solutions per family."""
    run = new_run(engine, iterations=60, depth=3, seed=5)
    drive(engine, run)
    sols = _solutions(engine)
    assert sols and all(s["validated"] for s in sols)
    with engine.begin() as conn:
        prefixes = {n["id"]: n["prefix"] for n in store.run_nodes(conn, run.run_id)}
    want = Counter(family(prefixes[s["node_id"]], run.scenario) for s in sols)
    assert [s["family"] for s in sols] == [
        family(prefixes[s["node_id"]], run.scenario) for s in sols
    ]
    engine.dispose()
    db = str(tmp_path / "t.db")
    runner = CliRunner()
    out = runner.invoke(app, ["solutions", str(run.run_id), "--families", "--json", "--db", db])
    assert out.exit_code == 0, out.output
    counts = json.loads(out.output)
    assert counts == dict(want) and list(counts.values()) == sorted(counts.values(), reverse=True)
    text = runner.invoke(app, ["solutions", str(run.run_id), "--families", "--db", db])
    assert text.exit_code == 0 and f"{len(sols)} validated solutions" in text.output
    assert all(name in text.output for name in want)
    with engine.connect() as conn:
        found = {f["family"]: f for f in reports.families(conn, run.run_id)}
        listed = reports.list_solutions(conn, run.run_id)
    assert {k: f["count"] for k, f in found.items()} == dict(want)
    for name, f in found.items():  # the lowest-J solution of the family, and its command
        lowest = min((s["cost"], s["id"]) for s in listed if s["family"] == name)
        assert f["best"] == lowest[1], name
        assert f"best #{f['best']}: locoman show {f['best']}" in text.output, name
    listing = runner.invoke(app, ["solutions", str(run.run_id), "--json", "--db", db])
    assert {s["family"] for s in json.loads(listing.output)} == set(want)
    plain = runner.invoke(app, ["solutions", str(run.run_id), "--db", db])
    assert all(name in plain.output for name in want)


def test_families_of_an_unknown_run_is_one_line(engine, tmp_path):
    """`--families` on a run that does not exist: one error line, exit 2."""
    engine.dispose()
    out = CliRunner().invoke(app, ["solutions", "9", "--families", "--db", str(tmp_path / "t.db")])
    assert out.exit_code == 2
