"""Fixtures of the dashboard tests: a database with two finished instant-solver runs."""

from __future__ import annotations

import pytest

from locoman.coordinator.queue.runner import run_embedded


@pytest.fixture(scope="package")
def two_runs(tmp_path_factory):
    """A database file with run 1 (the paper's rules) and run 2 (the discovery rules),
    each 20 expansions of the instant solver on scenario 1."""
    db = tmp_path_factory.mktemp("dash") / "two.db"
    for rules in ("paper", "discovery"):
        run_embedded(
            "scenario1",
            iterations=20,
            seed=3,
            workers=1,
            db=db,
            solver="instant",
            timeout_s=60,
            search={"rules": rules},
        )
    return db
