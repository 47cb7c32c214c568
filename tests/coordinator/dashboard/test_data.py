"""The dashboard's views on a real database file of two instant-solver runs."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from locoman.common.errors import LocomanError, StoreError
from locoman.coordinator import reports, store
from locoman.coordinator.dashboard import data


@pytest.fixture
def conn(two_runs):
    engine = store.open_reader(two_runs)
    with engine.connect() as c:
        yield c
    engine.dispose()


def test_runs_lists_every_run_with_its_rules_and_counts(conn):
    """``runs`` lists the runs newest first, each with the rules it ran with and the counts
    ``locoman status`` reports for it."""
    rows = data.runs(conn)
    assert [r.run_id for r in rows] == [2, 1]
    by_id = {r.run_id: r for r in rows}
    assert (by_id[1].rules.rules, by_id[1].rules.expansion, by_id[1].rules.order) == (
        "paper",
        "full",
        "random",
    )
    assert by_id[1].rules.goal_only_at_limit is False
    assert (by_id[2].rules.rules, by_id[2].rules.expansion) == ("discovery", "widening")
    assert by_id[2].rules.goal_only_at_limit is True
    for r in rows:
        p = reports.progress(conn, r.run_id)
        got = (r.status, r.iterations, r.budget, r.feasible, r.pruned, r.solutions, r.validated)
        want = ("done", p["iterations"], p["budget"], p["feasible"], p["pruned"])
        assert got == (*want, p["solutions"], p["validated"])
        assert r.rules.seed == 3 and r.rules.depth == p["depth"]


def test_run_view_holds_the_curve_tree_times_and_families(conn):
    """The selected run's curve has one point per TO solve (validated ones apart, the first
    marked), its tree, solve times and families are the read side's."""
    v = data.run_view(conn, 1)
    p = reports.progress(conn, 1)
    assert len(v.curve.to_s) == p["solutions"] and len(v.curve.validated_s) == p["validated"]
    assert v.curve.validated_s and v.curve.first_solution_s == v.curve.validated_s[0]
    assert v.curve.to_s == sorted(v.curve.to_s) and v.curve.to_s[0] >= 0
    assert v.curve.first_solution_s == pytest.approx(v.run.first_solution_s)
    assert [d.__dict__ for d in v.depths] == reports.tree_by_depth(conn, 1)
    times = reports.solve_times(conn, 1)
    assert (v.kin.count, v.to.count) == (len(times["kin"]), len(times["to"]))
    assert sum(v.kin.counts) == v.kin.count and len(v.kin.edges) == len(v.kin.counts) + 1
    assert sum(f.count for f in v.families) == p["validated"]
    assert {f.family: f.count for f in v.families} == reports.family_counts(conn, 1)
    assert v.solutions_matching == p["solutions"] == len(v.solutions)


def test_solutions_filters_keep_only_what_they_name(conn):
    """The verdict and family filters keep exactly the matching solutions."""
    every = data.run_view(conn, 2).solutions
    ok = data.run_view(conn, 2, verdict="validated")
    bad = data.run_view(conn, 2, verdict="failed")
    assert ok.solutions and all(s.validated for s in ok.solutions)
    assert not any(s.validated for s in bad.solutions)
    assert ok.solutions_matching + bad.solutions_matching == len(every)
    family = ok.family_names[0]
    one = data.run_view(conn, 2, verdict="all", family=family)
    assert one.solutions_matching == sum(s.family == family for s in every) > 0
    assert {s.family for s in one.solutions} == {family}


def test_unknown_run_and_verdict_are_refused(conn):
    """An unknown run is a ``StoreError``, an unknown verdict a ``LocomanError``."""
    with pytest.raises(StoreError, match="unknown run 9"):
        data.run_view(conn, 9)
    with pytest.raises(LocomanError, match="verdict 'maybe'"):
        data.run_view(conn, 1, verdict="maybe")


def test_distribution_quantiles_match_numpy_and_bins_count_every_value():
    """Quantiles are numpy's (linear) ones; every value lands in one bin, the maximum in
    the last."""
    values = [0.3, 1.2, 0.05, 7.5, 2.0, 2.0, 0.9, 3.3, 0.0, 5.1, 4.4]
    d = data.distribution("to", values, bins=4)
    for got, q in ((d.p10_s, 0.1), (d.median_s, 0.5), (d.p90_s, 0.9)):
        assert got == pytest.approx(np.quantile(values, q))
    assert d.max_s == 7.5 and d.total_s == pytest.approx(sum(values))
    assert d.counts == list(np.histogram(values, bins=4, range=(0, 7.5))[0])
    assert data.distribution("kin", []).count == 0


def test_state_selects_the_newest_run_and_compares_a_pair(conn, two_runs):
    """The polled document selects the newest run by default and carries the comparison
    of the pair asked for."""
    s = data.state(conn, str(two_runs), pair=(1, 2))
    assert s.run.run.run_id == 2 and [r.run_id for r in s.runs] == [2, 1]
    assert (s.compare.a.run_id, s.compare.b.run_id) == (1, 2)
    assert s.to_json()["compare"]["rows"][0]["key"] == "scenario"


def test_views_of_ended_runs_are_kept_and_of_open_runs_rebuilt(two_runs, tmp_path):
    """``Kept`` builds an ended run's view and summary once and hands the same back on the
    next poll; an open (running) run's are built again on every poll."""
    db = tmp_path / "kept.db"
    shutil.copy(two_runs, db)
    writer = store.open_store(db)
    with writer.begin() as c:
        store.update_run(c, 2, status="running")
    writer.dispose()
    kept = data.Kept()
    engine = store.open_reader(db)
    with engine.connect() as c:
        first = data.state(c, str(db), 1, pair=(1, 2), kept=kept)
        again = data.state(c, str(db), 1, pair=(1, 2), kept=kept)
        assert again.run is first.run and again.run == data.run_view(c, 1)
        assert again.compare.a is first.compare.a
        assert again.compare.b is not first.compare.b and again.compare.b == first.compare.b
        live = [data.state(c, str(db), 2, kept=kept).run for _ in range(2)]
        assert live[0] is not live[1] and live[0].run.status == "running"
    engine.dispose()


def test_a_database_without_runs_is_an_empty_state(tmp_path):
    """A fresh database (schema, no run) gives an empty run list and no selected run."""
    db = tmp_path / "empty.db"
    store.open_store(db).dispose()
    engine = store.open_reader(db)
    with engine.connect() as c:
        s = data.state(c, str(db))
    engine.dispose()
    assert (s.runs, s.run, s.compare, s.coordinator_live) == ([], None, None, False)
