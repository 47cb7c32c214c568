"""``INSERT ... ON CONFLICT DO NOTHING`` on every dialect: the idempotent writes.

A result is recorded idempotently by job id (a solution, a rollout) and the result
cache keeps its first writer; SQLite and PostgreSQL say so in one statement (prepared
once per table, ``coordinator.store.prepared``), any other dialect checks first (the
caller's transaction makes that safe for one writer).
"""

from __future__ import annotations

import functools

from sqlalchemy import Connection, Table, insert, select

from locoman.coordinator.store.prepared import Prepared, all_columns, full_row


@functools.cache
def _prepared(dialect: str, table: Table, conflict: tuple[str, ...]) -> Prepared:
    if dialect == "sqlite":
        from sqlalchemy.dialects.sqlite import insert as dialect_insert
    else:
        from sqlalchemy.dialects.postgresql import insert as dialect_insert
    stmt = all_columns(dialect_insert(table), table)
    return Prepared(stmt.on_conflict_do_nothing(index_elements=list(conflict)))


def insert_ignore(conn: Connection, table: Table, values: dict, conflict: list[str]) -> bool:
    """``INSERT ... ON CONFLICT DO NOTHING``; True if a row was written."""
    name = conn.dialect.name
    if name in ("sqlite", "postgresql"):
        stmt = _prepared(name, table, tuple(conflict))
        return stmt.run(conn, **full_row(table, values)).rowcount == 1
    where = [table.c[c] == values[c] for c in conflict]
    if conn.execute(select(table.c.id).where(*where)).first() is not None:
        return False
    conn.execute(insert(table).values(**values))
    return True
