"""Database files of an older schema version, for the in-place upgrade tests.

``old_file(path, version)`` writes today's tables (``coordinator.store.schema.metadata``) less
what every later version added (``ADDED``), one run row, and stamps ``user_version``.
"""

from __future__ import annotations

import re
import sqlite3

from sqlalchemy.dialects import sqlite
from sqlalchemy.schema import CreateTable

from locoman.coordinator.store.schema import metadata

ADDED = {
    4: ({"audits", "audit_verdicts"}, {"audit_id"}),
    5: (set(), {"guess_id"}),
    6: ({"simulations"}, {"simulate", "executed", "solution_id"}),
}
"""Version -> (tables, column names) it added; the column names are unique to one table."""


def old_file(path, version: int) -> None:
    """An SQLite file of schema ``version`` holding one finished run."""
    tables: set[str] = set()
    columns: set[str] = set()
    for v, (t, c) in ADDED.items():
        if v > version:
            tables |= t
            columns |= c
    added = re.compile(r"\b(" + "|".join(map(re.escape, sorted(columns))) + r")\b")
    con = sqlite3.connect(path)
    for table in metadata.sorted_tables:
        if table.name in tables:
            continue
        ddl = str(CreateTable(table).compile(dialect=sqlite.dialect()))
        lines = [line for line in ddl.splitlines() if not (columns and added.search(line))]
        con.execute(re.sub(r",\s*\)\s*$", "\n)", "\n".join(lines).rstrip()))
    con.execute(
        "INSERT INTO runs (scenario, scenario_text, iterations, depth, beta, seed, status, "
        "iterations_done, expansions_failed, use_cache, created_at) "
        "VALUES ('s', 't', 1, 1, 1.0, 0, 'done', 0, 0, 1, 0.0)"
    )
    con.execute(f"PRAGMA user_version = {version}")
    con.commit()
    con.close()
