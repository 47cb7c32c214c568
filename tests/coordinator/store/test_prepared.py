"""Prepared statements: the driver form writes and reads what Core's execute would."""

from __future__ import annotations

import pytest
from sqlalchemy import bindparam, insert, select, update
from sqlalchemy.exc import StatementError

from locoman.coordinator import store
from locoman.coordinator.store.prepared import Prepared, insert_all, update_by
from locoman.coordinator.store.schema import jobs, nodes
from tests.coordinator.conftest import new_run

_TYPES = "SELECT typeof(visits), typeof(cost_sum), typeof(terminal), cost_sum, terminal"


def _node(run_id: int, prefix: str) -> dict:
    return dict(run_id=run_id, depth=1, mode="m", prefix=prefix, status="open")


def test_insert_all_writes_the_row_core_insert_writes(engine):
    """A row from insert_all equals the row insert().values() writes from the same values:
    every default filled in, an int for a Float column stored as REAL, a bool as 1."""
    run = new_run(engine, iterations=5)
    values = dict(_node(run.run_id, "a"), cost_sum=2, terminal=True, created_at=1.0)
    with engine.begin() as conn:
        fast = insert_all(conn, nodes, values)
        core = conn.execute(
            insert(nodes).values(**dict(values, prefix="b")).returning(nodes.c.id)
        ).scalar_one()
        rows = [
            dict(conn.execute(select(nodes).where(nodes.c.id == i)).mappings().one())
            for i in (fast, core)
        ]
        types = [
            conn.exec_driver_sql(f"{_TYPES} FROM nodes WHERE id = {i}").one() for i in (fast, core)
        ]
    for row in rows:
        row.pop("id"), row.pop("prefix")
    assert rows[0] == rows[1] and types[0] == types[1] == ("integer", "real", "integer", 2.0, 1)


def test_update_by_and_many_change_what_core_would(engine):
    """update_by sets the named columns of one row (its row count returned); many runs a
    statement once per row of values."""
    run = new_run(engine, iterations=5)
    with engine.begin() as conn:
        ids = [insert_all(conn, nodes, dict(_node(run.run_id, p), created_at=1.0)) for p in "ab"]
        assert update_by(conn, nodes, "id", ids[0], exhausted=True, j_kin=3) == 1
        assert update_by(conn, nodes, "id", -1, exhausted=True) == 0
        stmt = Prepared(
            update(nodes).where(nodes.c.id == bindparam("node")).values(visits=bindparam("n"))
        )
        stmt.many(conn, [{"node": ids[0], "n": 4}, {"node": ids[1], "n": 5}])
        got = conn.execute(
            select(nodes.c.exhausted, nodes.c.j_kin, nodes.c.visits)
            .where(nodes.c.id.in_(ids))
            .order_by(nodes.c.id)
        ).all()
    assert [tuple(r) for r in got] == [(True, 3.0, 4), (False, None, 5)]


def test_a_statement_the_driver_form_cannot_express_runs_through_core(engine):
    """An expanding IN has no driver form: the statement still runs (Core's execute)."""
    run = new_run(engine, iterations=5)
    stmt = Prepared(
        select(jobs.c.id).where(jobs.c.status.in_(store.ACTIVE), jobs.c.run_id == bindparam("run"))
    )
    with engine.begin() as conn:
        ids = [r[0] for r in stmt.run(conn, run=run.run_id)]
        assert ids == [j.id for j in store.active_jobs(conn, run.run_id)]
    assert stmt._driver["sqlite"] is None


def test_the_driver_form_checks_values_as_core_does(engine):
    """A value its column type refuses (a string for a Boolean) raises as under Core."""
    run = new_run(engine, iterations=5)
    values = dict(_node(run.run_id, "a"), terminal="yes", created_at=1.0)
    with engine.begin() as conn:
        with pytest.raises(StatementError, match="Not a boolean value"):
            conn.execute(insert(nodes).values(**values))
        with pytest.raises(StatementError, match="Not a boolean value"):
            insert_all(conn, nodes, values)


def test_insert_all_refuses_an_unknown_column(engine):
    """A column the table does not have is one ValueError naming it, nothing written."""
    with engine.begin() as conn, pytest.raises(ValueError, match="no column.*colour"):
        insert_all(conn, nodes, {"colour": 1})
