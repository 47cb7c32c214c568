"""Engines on a search database: writers, read-only readers, and the checks at ``--db``.

Any SQLAlchemy URL works; SQLite is the default (a plain path or ``sqlite:///x.db``).
For SQLite a connect event sets WAL and ``synchronous=NORMAL`` and every write
transaction starts with ``BEGIN IMMEDIATE`` (one writer, no upgrade deadlocks).

Before SQLite is asked anything the path is checked, so a bad ``--db`` is one line and
touches nothing: a directory, a missing parent directory, or a file that is not an
SQLite database is refused. Readers never write: they open ``file:…?mode=ro`` with
``query_only``, or ``immutable=1`` when the directory is not writable and no ``-wal``
file is present (a WAL database without its ``-shm`` cannot be opened ``mode=ro``
there; without a ``-wal`` file the main file holds every committed change).

Schema version: a new SQLite file gets ``PRAGMA user_version = SCHEMA_VERSION``; a file
with another version (an older unstamped one reads 0) is refused by writers and readers
alike with one line naming both versions, before anything is written; a writer upgrades
in place a file of a version ``schema.UPGRADES`` knows (3: additions only).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from sqlalchemy import Connection, Engine, create_engine, event
from sqlalchemy.engine import URL, make_url
from sqlalchemy.exc import ArgumentError, SQLAlchemyError

from locoman.common.errors import StoreError
from locoman.coordinator.store.schema import SCHEMA_VERSION, UPGRADES, metadata

DEFAULT_DB = "locoman.db"
SQLITE_MAGIC = b"SQLite format 3\x00"


def db_url(db: str | Path | None) -> str:
    """A plain path (default ``./locoman.db``) or any SQLAlchemy URL -> a URL string."""
    db = str(db or DEFAULT_DB)
    return db if "://" in db else f"sqlite:///{db}"


def _url(db: str | Path | None) -> URL:
    text = db_url(db)
    try:
        return make_url(text)
    except ArgumentError as exc:
        raise StoreError(f"invalid database URL {text!r}: {exc}") from None


def check_sqlite_path(path: str, readonly: bool) -> Path:
    """Refuse a path SQLite would fail on (or, for a writer, create in the wrong place)."""
    if not path or path == ":memory:":
        if readonly:
            raise StoreError("no database at ':memory:' (nothing to read)")
        return Path(":memory:")
    p = Path(path)
    if p.is_dir():
        raise StoreError(f"--db {path}: is a directory, not a database file")
    if not p.exists():
        if readonly:
            raise StoreError(f"--db {path}: no database there (nothing to read yet)")
        if not p.parent.is_dir():
            raise StoreError(f"--db {path}: directory {p.parent} does not exist")
        return p
    try:
        with p.open("rb") as f:
            head = f.read(len(SQLITE_MAGIC))
    except OSError as exc:
        raise StoreError(f"--db {path}: cannot read it ({exc.strerror})") from None
    if head and head != SQLITE_MAGIC:
        raise StoreError(f"--db {path}: not an SQLite database")
    if not head and readonly:
        raise StoreError(f"--db {path}: an empty file, not a locoman database")
    return p


def _readonly_database(p: Path) -> str:
    wal = p.with_name(p.name + "-wal")
    if not os.access(p.parent, os.W_OK) and not wal.exists():
        return f"file:{p.resolve()}?immutable=1"
    return f"file:{p.resolve()}?mode=ro"


def make_engine(db: str | Path | None = None, readonly: bool = False) -> Engine:
    """Engine for ``db``; SQLite gets WAL, synchronous=NORMAL and BEGIN IMMEDIATE writers.

    ``readonly`` opens SQLite read-only (see the module doc) with ``query_only`` on.
    """
    url = _url(db)
    sqlite = url.get_backend_name() == "sqlite"
    if sqlite:
        p = check_sqlite_path(url.database or "", readonly)
        if readonly:
            url = url.set(database=_readonly_database(p), query={"uri": "true"})
    try:
        engine = create_engine(url)
    except Exception as exc:
        raise StoreError(f"cannot open database {db_url(db)!r}: {exc}") from None
    if sqlite:
        _sqlite_events(engine, readonly)
    return engine


def _sqlite_events(engine: Engine, readonly: bool) -> None:
    @event.listens_for(engine, "connect")
    def _connect(dbapi_connection: Any, _record: Any) -> None:
        dbapi_connection.isolation_level = None  # we emit BEGIN ourselves
        cur = dbapi_connection.cursor()
        if readonly:
            cur.execute("PRAGMA query_only = ON")
        else:
            cur.execute("PRAGMA journal_mode = WAL")
            cur.execute("PRAGMA synchronous = NORMAL")
            cur.execute("PRAGMA foreign_keys = ON")
        cur.execute("PRAGMA busy_timeout = 5000")
        cur.close()

    @event.listens_for(engine, "begin")
    def _begin(conn: Connection) -> None:
        conn.exec_driver_sql("BEGIN" if readonly else "BEGIN IMMEDIATE")


def schema_version(conn: Connection) -> int | None:
    """The file's ``user_version``; None for an empty file (no tables yet) or not SQLite."""
    if conn.dialect.name != "sqlite":
        return None
    if conn.exec_driver_sql("SELECT count(*) FROM sqlite_master WHERE type = 'table'").scalar():
        return int(conn.exec_driver_sql("PRAGMA user_version").scalar())
    return None


def check_version(conn: Connection, where: str, upgradable: bool = False) -> None:
    """Refuse a database written by another schema version (one ``StoreError`` line);
    ``upgradable``: a writer accepts a version ``UPGRADES`` lifts to this one."""
    found = schema_version(conn)
    if upgradable and found in UPGRADES:
        return
    if found is not None and found != SCHEMA_VERSION:
        age = "an older" if found < SCHEMA_VERSION else "a newer"
        raise StoreError(
            f"--db {where}: schema version {found} is {age} layout than this locoman's "
            f"{SCHEMA_VERSION}; use a new database file"
        )


def create_schema(engine: Engine) -> None:
    """Create missing tables (idempotent), upgrade an older file ``UPGRADES`` knows, and
    stamp the version; a database of another version, or one that refuses, is one
    ``StoreError``."""
    try:
        with engine.begin() as conn:
            check_version(conn, _shown(engine), upgradable=True)
            found = schema_version(conn)
            metadata.create_all(conn)
            while found is not None and found < SCHEMA_VERSION:
                for sql in UPGRADES[found]:
                    conn.exec_driver_sql(sql)
                found += 1
            if conn.dialect.name == "sqlite":
                conn.exec_driver_sql(f"PRAGMA user_version = {SCHEMA_VERSION}")
    except SQLAlchemyError as exc:
        orig = getattr(exc, "orig", None) or exc
        raise StoreError(f"cannot use database {engine.url}: {orig}") from None


def _shown(engine: Engine) -> str:
    return engine.url.database or str(engine.url)


def open_store(db: str | Path | None = None) -> Engine:
    """A writer engine with the schema in place."""
    engine = make_engine(db)
    create_schema(engine)
    return engine


def open_reader(db: str | Path | None = None) -> Engine:
    """A read-only engine (readers work without write access to the database)."""
    engine = make_engine(db, readonly=True)
    try:
        with engine.connect() as conn:
            check_version(conn, str(db or DEFAULT_DB))
    except SQLAlchemyError as exc:
        engine.dispose()
        orig = getattr(exc, "orig", None) or exc
        raise StoreError(f"cannot read database {db_url(db)}: {orig}") from None
    except StoreError:
        engine.dispose()
        raise
    return engine
