"""`locoman run --time-limit`: the search stops at the limit and stays resumable."""

from __future__ import annotations

from locoman.coordinator import store
from locoman.coordinator.queue.runner import run_embedded


def test_a_time_limit_stops_the_search_and_leaves_the_run_resumable(tmp_path):
    """With a budget it cannot finish in, the run stops after the time limit: the summary
    says so, the run row stays `running` (a coordinator resumes it), nothing is lost."""
    db = tmp_path / "t.db"
    summary = run_embedded(
        "scenario1",
        iterations=10_000,
        workers=1,
        db=db,
        solver="sleep:0.1",
        time_limit_s=12.0,  # worker start-up included
        timeout_s=60,
    )
    assert summary["stopped"] == "time limit 12 s"
    assert "stopped at the time limit" in summary["reason"]
    assert 0 < summary["iterations"] < 10_000
    engine = store.open_reader(db)
    with engine.connect() as conn:
        assert store.get_run(conn, summary["run_id"])["status"] == "running"
    engine.dispose()
