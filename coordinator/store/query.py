"""``locoman query``: one read-only statement, a PRAGMA that only reads, or the
``.tables`` / ``.schema [TABLE]`` shortcuts, on an engine opened read-only besides.
"""

from __future__ import annotations

import re
from pathlib import Path

from sqlalchemy import Connection, func, inspect, select
from sqlalchemy.exc import DBAPIError, OperationalError

from locoman.common.errors import StoreError
from locoman.coordinator.store.db import make_engine
from locoman.coordinator.store.schema import describe_schema, metadata

_READ_ONLY = ("select", "with", "explain", "values")
#: PRAGMAs that only read whatever their argument (a table or index name, a count)
_PRAGMAS_WITH_ARG = (
    "table_info", "table_xinfo", "index_list", "index_info", "index_xinfo",
    "foreign_key_list", "foreign_key_check", "integrity_check", "quick_check",
)  # fmt: skip
#: PRAGMAs that only read when given no value (``PRAGMA user_version = 7`` writes)
_PRAGMAS_BARE = (
    "table_list", "user_version", "schema_version", "page_count", "page_size",
    "freelist_count", "database_list", "compile_options", "data_version", "encoding",
)  # fmt: skip
_PRAGMA = re.compile(
    r"^pragma\s+(?:main\.)?(\w+)\s*(\(\s*(['\"]?)\w+\3\s*\))?\s*;?$", re.IGNORECASE
)
_DOT = re.compile(r"^\.(tables|schema)(?:\s+(\w+))?\s*;?$")
QUERY_HELP = "SELECT/WITH/EXPLAIN, PRAGMA table_info(T) or another that reads, .tables, .schema [T]"


def _read_only(sql: str) -> bool:
    """Whether ``sql`` is a statement ``readonly_query`` runs (the engine is read-only too)."""
    text = sql.strip()
    pragma = _PRAGMA.match(text)
    if pragma is not None:
        name, arg = pragma.group(1).lower(), pragma.group(2)
        return name in _PRAGMAS_WITH_ARG or (name in _PRAGMAS_BARE and arg is None)
    words = text.lstrip("(").split(None, 1)
    return bool(words) and words[0].lower() in _READ_ONLY


def _dot_command(conn: Connection, command: str, table: str | None):
    """``.tables``: every table with its row count; ``.schema [TABLE]``: the columns
    (``schema.describe_schema``), as (columns, rows) like a query's."""
    if command == "schema":
        rows = [
            (c.table, c.name, c.type, c.nullable, c.primary_key, c.references)
            for c in describe_schema(table)
        ]
        return ["table", "column", "type", "nullable", "primary_key", "references"], rows
    if table is not None:
        raise StoreError(".tables takes no argument (.schema TABLE shows one table)")
    present = set(inspect(conn).get_table_names())
    rows = [
        (t.name, conn.execute(select(func.count()).select_from(t)).scalar_one())
        for t in metadata.tables.values()
        if t.name in present
    ]
    return ["table", "rows"], rows


def readonly_query(db: str | Path | None, sql: str) -> tuple[list[str], list[tuple]]:
    """Run one read-only statement (``QUERY_HELP``: a query, a PRAGMA that only reads, or
    the shortcuts ``.tables`` and ``.schema [TABLE]``); anything that could write raises
    ``StoreError``, and the database is opened read-only besides."""
    dot = _DOT.match(sql.strip())
    if dot is None and not _read_only(sql):
        text = " ".join(sql.split())
        if not text:
            raise StoreError(f"refused: an empty statement; use {QUERY_HELP}")
        what = f"{text[:40]!r}" + (" …" if len(text) > 40 else "")
        raise StoreError(
            f"refused: locoman query is read-only and {what} could write; use {QUERY_HELP}"
        )
    engine = make_engine(db, readonly=True)
    try:
        with engine.connect() as conn:
            if dot is not None:
                return _dot_command(conn, dot.group(1), dot.group(2))
            result = conn.exec_driver_sql(sql)
            columns = list(result.keys())
            rows = [tuple(r) for r in result.all()]
            conn.rollback()
    except OperationalError as exc:
        msg = str(exc.orig) if exc.orig is not None else str(exc)
        if "readonly" in msg or "read-only" in msg or "query_only" in msg:
            raise StoreError(f"refused: the database is opened read-only ({msg})") from None
        raise StoreError(f"query failed: {msg}") from None
    except DBAPIError as exc:
        raise StoreError(f"query failed: {exc.orig}") from None
    finally:
        engine.dispose()
    return columns, rows
