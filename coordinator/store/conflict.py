"""``INSERT ... ON CONFLICT DO NOTHING`` on every dialect: the idempotent writes.

A result is recorded idempotently by job id (a solution, a rollout) and the result
cache keeps its first writer; SQLite and PostgreSQL say so in one statement, any other
dialect checks first (the caller's transaction makes that safe for one writer).
"""

from __future__ import annotations

from sqlalchemy import Connection, Table, insert, select


def insert_ignore(conn: Connection, table: Table, values: dict, conflict: list[str]) -> bool:
    """``INSERT ... ON CONFLICT DO NOTHING``; True if a row was written."""
    name = conn.dialect.name
    if name in ("sqlite", "postgresql"):
        if name == "sqlite":
            from sqlalchemy.dialects.sqlite import insert as dialect_insert
        else:
            from sqlalchemy.dialects.postgresql import insert as dialect_insert
        stmt = (
            dialect_insert(table).values(**values).on_conflict_do_nothing(index_elements=conflict)
        )
        return conn.execute(stmt).rowcount == 1
    where = [table.c[c] == values[c] for c in conflict]
    if conn.execute(select(table.c.id).where(*where)).first() is not None:
        return False
    conn.execute(insert(table).values(**values))
    return True
