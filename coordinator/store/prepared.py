"""Statements built once: the coordinator's hot reads and writes without per-call building.

SQLAlchemy Core builds a statement, computes its cache key and looks up its compiled
form at every call (~0.2 ms each); the coordinator runs ~14 statements per job. A
``Prepared`` is a Core statement built once, with a named ``bindparam`` for every value
that changes from call to call (constants stay literal values of the statement). On
SQLite it runs as its compiled SQL text through the driver (``exec_driver_sql``, ~15 µs):
compiled once per dialect, each value passed through its column type's bind processor
exactly as ``Connection.execute`` would (a Boolean becomes 0/1, a Float a float). On any
other dialect, or for a statement the driver form cannot express (Python-side column
defaults, expanding ``IN``), it runs as the built statement (``Connection.execute``,
SQLAlchemy's compiled cache).

Rows come back as the driver returns them (no result processing): a ``Prepared`` reads
only columns whose driver values are already what the caller needs, and an INSERT's new
id is ``insert_id``. ``insert_all`` writes a row giving every column a value: the
caller's, else the column's scalar default, else NULL, as ``insert(table).values(...)``
would.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from sqlalchemy import Connection, CursorResult, Executable, Table, bindparam, insert, update
from sqlalchemy.exc import StatementError

_REQUIRED = object()
_Form = tuple[str, list[tuple[str, Any, Callable | None]]]
"""SQL text and its parameters in order: (name, constant or ``_REQUIRED``, bind processor)."""


class Prepared:
    """A Core statement built once; ``run`` executes it with named values."""

    def __init__(self, stmt: Executable) -> None:
        self.stmt = stmt
        self._driver: dict[str, _Form | None] = {}

    def _form(self, conn: Connection) -> _Form | None:
        """The driver form on this dialect (compiled once), or None where only
        ``Connection.execute`` is right (not SQLite, or the statement needs SQLAlchemy at
        execution time)."""
        dialect = conn.dialect
        if dialect.name in self._driver:
            return self._driver[dialect.name]
        form = None
        if dialect.name == "sqlite":
            compiled = self.stmt.compile(dialect=dialect)
            plain = not (
                compiled.insert_prefetch
                or compiled.update_prefetch
                or compiled.literal_execute_params
                or compiled.post_compile_params
            )
            if plain and compiled.positional:
                slots = []
                for name in compiled.positiontup or ():
                    bind = compiled.binds[name]
                    value = _REQUIRED if bind.required else bind.effective_value
                    slots.append(
                        (name, value, bind.type.dialect_impl(dialect).bind_processor(dialect))
                    )
                form = (compiled.string, slots)
        self._driver[dialect.name] = form
        return form

    @staticmethod
    def _args(form: _Form, values: Mapping[str, Any]) -> tuple:
        """The driver's parameters; a value its type refuses raises ``StatementError``
        (as under ``Connection.execute``)."""
        out = []
        try:
            for name, constant, process in form[1]:
                value = values[name] if constant is _REQUIRED else constant
                out.append(value if process is None or value is None else process(value))
        except (KeyError, TypeError, ValueError) as exc:
            text = f"({type(exc).__module__}.{type(exc).__name__}) {exc}"
            raise StatementError(text, form[0], dict(values), exc) from exc
        return tuple(out)

    def run(self, conn: Connection, **values: Any) -> CursorResult:
        """Execute with ``values`` (one per ``bindparam`` of the statement)."""
        form = self._form(conn)
        if form is None:
            return conn.execute(self.stmt, values)
        return conn.exec_driver_sql(form[0], self._args(form, values))

    def many(self, conn: Connection, rows: Sequence[Mapping[str, Any]]) -> None:
        """Execute once per row of values (the driver's ``executemany``)."""
        if not rows:
            return
        form = self._form(conn)
        if form is None:
            conn.execute(self.stmt, list(rows))
        else:
            conn.exec_driver_sql(form[0], [self._args(form, row) for row in rows])

    def insert_id(self, conn: Connection, **values: Any) -> int:
        """Execute an INSERT; the new row's integer primary key."""
        form = self._form(conn)
        if form is None:
            return int(conn.execute(self.stmt, values).inserted_primary_key[0])
        return int(conn.exec_driver_sql(form[0], self._args(form, values)).lastrowid)


def _default(column: Any) -> Any:
    default = column.default
    if default is None:
        return None
    if not default.is_scalar:
        raise ValueError(f"column {column} has a non-scalar default")
    return default.arg


@functools.cache
def _columns(table: Table) -> dict[str, Any]:
    """The columns an INSERT sets (all but an autoincrement key) -> their scalar default."""
    return {c.name: _default(c) for c in table.c if c is not table.autoincrement_column}


def full_row(table: Table, values: Mapping[str, Any]) -> dict[str, Any]:
    """``values`` with every other column of an INSERT at its default (else NULL), as
    ``v_<column>`` parameters; an unknown column name raises ``ValueError``."""
    defaults = _columns(table)
    unknown = values.keys() - defaults.keys()
    if unknown:
        raise ValueError(f"table {table.name} has no column(s) {', '.join(sorted(unknown))}")
    return {f"v_{name}": values.get(name, default) for name, default in defaults.items()}


def all_columns(stmt: Any, table: Table) -> Any:
    """``stmt`` (an INSERT of ``table``) with a ``v_<column>`` parameter for every column."""
    return stmt.values({name: bindparam(f"v_{name}") for name in _columns(table)})


@functools.cache
def _insert_all(table: Table) -> Prepared:
    return Prepared(all_columns(insert(table), table))


def insert_all(conn: Connection, table: Table, values: Mapping[str, Any]) -> int:
    """INSERT one row of ``table`` with every column set (``values``, else the column's
    default, else NULL); its new id. An unknown column name raises ``ValueError``."""
    return _insert_all(table).insert_id(conn, **full_row(table, values))


@functools.cache
def updater(table: Table, key: str, columns: tuple[str, ...]) -> Prepared:
    """``UPDATE table SET columns... WHERE key = :w_key`` (values as ``v_<column>``)."""
    return Prepared(
        update(table)
        .where(table.c[key] == bindparam(f"w_{key}"))
        .values({name: bindparam(f"v_{name}") for name in columns})
    )


def update_by(conn: Connection, table: Table, key: str, key_value: Any, **values: Any) -> int:
    """``UPDATE table SET values WHERE key = key_value``; the number of rows changed."""
    names = tuple(sorted(values))
    params = {f"v_{name}": values[name] for name in names}
    return updater(table, key, names).run(conn, **{f"w_{key}": key_value}, **params).rowcount
