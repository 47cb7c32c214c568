"""The search tree in SQL: tables ``runs``, ``nodes``, ``jobs``, ``solutions`` (DESIGN.md).

SQLAlchemy Core on the hot paths; any SQLAlchemy URL works, SQLite is the default
(a plain path or ``sqlite:///locoman.db``). For SQLite a connect event sets WAL and
``synchronous=NORMAL`` and every write transaction starts with ``BEGIN IMMEDIATE``
(one writer, no upgrade deadlocks). The caller owns the connection: every
repository function takes a ``Connection`` that is inside a transaction
(``with engine.begin() as conn``). Results are recorded idempotently by job id: a
job leaves ``queued``/``leased`` exactly once (conditional UPDATE) and a solution
row is ``INSERT ... ON CONFLICT (job_id) DO NOTHING``.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

from sqlalchemy import (
    Boolean,
    Column,
    Connection,
    Engine,
    Float,
    ForeignKey,
    Index,
    Integer,
    LargeBinary,
    MetaData,
    String,
    Table,
    Text,
    create_engine,
    event,
    insert,
    select,
    update,
)
from sqlalchemy.engine import make_url
from sqlalchemy.exc import ArgumentError

from common.errors import StoreError

DEFAULT_DB = "locoman.db"
ACTIVE = ("queued", "leased")

metadata = MetaData()

runs = Table(
    "runs",
    metadata,
    Column("id", Integer, primary_key=True),
    Column("scenario", String, nullable=False),
    Column("scenario_text", Text, nullable=False),
    Column("iterations", Integer, nullable=False),
    Column("depth", Integer, nullable=False),
    Column("beta", Float, nullable=False),
    Column("seed", Integer, nullable=False),
    Column("status", String, nullable=False, default="queued"),
    Column("reason", Text),
    Column("iterations_done", Integer, nullable=False, default=0),
    Column("expansions_failed", Integer, nullable=False, default=0),
    Column("rng_state", Text),
    Column("created_at", Float, nullable=False),
    Column("started_at", Float),
    Column("finished_at", Float),
)

nodes = Table(
    "nodes",
    metadata,
    Column("id", Integer, primary_key=True),
    Column("run_id", Integer, ForeignKey("runs.id"), nullable=False),
    Column("parent_id", Integer, ForeignKey("nodes.id")),
    Column("depth", Integer, nullable=False),
    Column("mode", Text, nullable=False),
    Column("prefix", Text, nullable=False),
    Column("status", String, nullable=False),
    Column("terminal", Boolean, nullable=False, default=False),
    Column("goal", Boolean, nullable=False, default=False),
    Column("exhausted", Boolean, nullable=False, default=False),
    Column("visits", Integer, nullable=False, default=0),
    Column("cost_sum", Float, nullable=False, default=0.0),
    Column("j_kin", Float),
    Column("j_to", Float),
    Column("successor_order", Text, nullable=False, default="[]"),
    Column("next_successor", Integer, nullable=False, default=0),
    Column("configurations", LargeBinary),
    Column("kin_job_id", Integer),
    Column("kin_solve_time_s", Float),
    Column("kin_iterations", Integer),
    Column("kin_status", String),
    Column("max_violation", Float),
    Column("reason", Text),
    Column("created_at", Float, nullable=False),
    Index("ix_nodes_run_prefix", "run_id", "prefix", unique=True),
    Index("ix_nodes_parent", "parent_id"),
)

jobs = Table(
    "jobs",
    metadata,
    Column("id", Integer, primary_key=True),
    Column("run_id", Integer, ForeignKey("runs.id"), nullable=False),
    Column("node_id", Integer, ForeignKey("nodes.id"), nullable=False),
    Column("kind", String, nullable=False),
    Column("prefix", Text, nullable=False),
    Column("status", String, nullable=False, default="queued"),
    Column("attempts", Integer, nullable=False, default=0),
    Column("worker", String),
    Column("lease_until", Float),
    Column("created_at", Float, nullable=False),
    Column("leased_at", Float),
    Column("finished_at", Float),
    Column("solve_time_s", Float),
    Column("child_id", Integer, ForeignKey("nodes.id")),
    Column("error", Text),
    Index("ix_jobs_status", "status", "run_id"),
)

solutions = Table(
    "solutions",
    metadata,
    Column("id", Integer, primary_key=True),
    Column("run_id", Integer, ForeignKey("runs.id"), nullable=False),
    Column("node_id", Integer, ForeignKey("nodes.id"), nullable=False),
    Column("job_id", Integer, ForeignKey("jobs.id"), nullable=False, unique=True),
    Column("converged", Boolean, nullable=False),
    Column("valid", Boolean, nullable=False),
    Column("j_res", Float),
    Column("j_jerk", Float),
    Column("j_to", Float),
    Column("durations", Text, nullable=False, default="[]"),
    Column("solve_time_s", Float),
    Column("iterations", Integer),
    Column("status", String),
    Column("residuals", Text, nullable=False, default="{}"),
    Column("trajectory", LargeBinary),
    Column("created_at", Float, nullable=False),
)


# ---------------------------------------------------------------- engines
def db_url(db: str | Path | None) -> str:
    """A plain path (default ``./locoman.db``) or any SQLAlchemy URL -> a URL string."""
    db = str(db or DEFAULT_DB)
    return db if "://" in db else f"sqlite:///{db}"


def make_engine(db: str | Path | None = None, readonly: bool = False) -> Engine:
    """Engine for ``db``; SQLite gets WAL, synchronous=NORMAL and BEGIN IMMEDIATE writers.

    ``readonly`` opens SQLite as ``file:...?mode=ro`` with ``query_only`` on.
    """
    url_text = db_url(db)
    try:
        url = make_url(url_text)
    except ArgumentError as exc:
        raise StoreError(f"invalid database URL {url_text!r}: {exc}") from None
    sqlite = url.get_backend_name() == "sqlite"
    if sqlite and readonly:
        path = url.database or ""
        if not path or path == ":memory:" or not Path(path).exists():
            raise StoreError(f"no database at {path or ':memory:'!r} (nothing to query yet)")
        url = url.set(database=f"file:{Path(path).resolve()}?mode=ro", query={"uri": "true"})
    try:
        engine = create_engine(url)
    except Exception as exc:
        raise StoreError(f"cannot open database {url_text!r}: {exc}") from None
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


def create_schema(engine: Engine) -> None:
    """Create missing tables (idempotent)."""
    metadata.create_all(engine)


def open_store(db: str | Path | None = None) -> Engine:
    """A writer engine with the schema in place."""
    engine = make_engine(db)
    create_schema(engine)
    return engine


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


# ---------------------------------------------------------------- runs
def insert_run(
    conn: Connection,
    scenario: str,
    scenario_text: str,
    iterations: int,
    depth: int,
    beta: float,
    seed: int,
) -> int:
    """A ``queued`` run; the coordinator picks it up (``locoman submit`` writes this row)."""
    row = conn.execute(
        insert(runs)
        .values(
            scenario=scenario,
            scenario_text=scenario_text,
            iterations=iterations,
            depth=depth,
            beta=beta,
            seed=seed,
            status="queued",
            created_at=time.time(),
        )
        .returning(runs.c.id)
    )
    return int(row.scalar_one())


def get_run(conn: Connection, run_id: int) -> dict:
    row = conn.execute(select(runs).where(runs.c.id == run_id)).mappings().first()
    if row is None:
        raise StoreError(f"unknown run {run_id}")
    return dict(row)


def run_ids(conn: Connection, status: tuple[str, ...]) -> list[int]:
    rows = conn.execute(select(runs.c.id).where(runs.c.status.in_(status)).order_by(runs.c.id))
    return [r[0] for r in rows]


def update_run(conn: Connection, run_id: int, **values: Any) -> None:
    conn.execute(update(runs).where(runs.c.id == run_id).values(**values))


# ---------------------------------------------------------------- jobs
def insert_job(conn: Connection, run_id: int, node_id: int, kind: str, prefix: str) -> int:
    row = conn.execute(
        insert(jobs)
        .values(
            run_id=run_id,
            node_id=node_id,
            kind=kind,
            prefix=prefix,
            status="queued",
            attempts=0,
            created_at=time.time(),
        )
        .returning(jobs.c.id)
    )
    return int(row.scalar_one())


def lease_job(conn: Connection, job_id: int, worker: str, lease_until: float) -> bool:
    """queued -> leased to ``worker`` (attempts + 1); False if the job was not queued."""
    res = conn.execute(
        update(jobs)
        .where(jobs.c.id == job_id, jobs.c.status == "queued")
        .values(
            status="leased",
            attempts=jobs.c.attempts + 1,
            worker=worker,
            lease_until=lease_until,
            leased_at=time.time(),
        )
    )
    return res.rowcount == 1


def requeue_job(conn: Connection, job_id: int, error: str | None) -> bool:
    """leased -> queued again (a lost lease or a failed attempt with retries left)."""
    res = conn.execute(
        update(jobs)
        .where(jobs.c.id == job_id, jobs.c.status.in_(ACTIVE))
        .values(status="queued", worker=None, lease_until=None, error=error)
    )
    return res.rowcount == 1


def finish_job(
    conn: Connection,
    job_id: int,
    status: str,
    solve_time_s: float | None = None,
    error: str | None = None,
    child_id: int | None = None,
) -> bool:
    """Active -> ``done``/``failed`` exactly once: False for a duplicate or late result."""
    values: dict[str, Any] = {"status": status, "finished_at": time.time(), "lease_until": None}
    if solve_time_s is not None:
        values["solve_time_s"] = solve_time_s
    if error is not None:
        values["error"] = error
    if child_id is not None:
        values["child_id"] = child_id
    res = conn.execute(
        update(jobs).where(jobs.c.id == job_id, jobs.c.status.in_(ACTIVE)).values(**values)
    )
    return res.rowcount == 1


def set_job_child(conn: Connection, job_id: int, child_id: int) -> None:
    conn.execute(update(jobs).where(jobs.c.id == job_id).values(child_id=child_id))


def active_jobs(conn: Connection, run_id: int | None = None) -> list[dict]:
    stmt = select(jobs).where(jobs.c.status.in_(ACTIVE)).order_by(jobs.c.id)
    if run_id is not None:
        stmt = stmt.where(jobs.c.run_id == run_id)
    return [dict(r) for r in conn.execute(stmt).mappings()]


def requeue_all_leased(conn: Connection) -> int:
    """Coordinator restart: every leased job goes back to queued (its worker is unknown)."""
    res = conn.execute(
        update(jobs)
        .where(jobs.c.status == "leased")
        .values(status="queued", worker=None, lease_until=None, error="coordinator restarted")
    )
    return res.rowcount


# ---------------------------------------------------------------- nodes
def insert_node(conn: Connection, **values: Any) -> int:
    values.setdefault("created_at", time.time())
    return int(conn.execute(insert(nodes).values(**values).returning(nodes.c.id)).scalar_one())


def update_node(conn: Connection, node_id: int, **values: Any) -> None:
    conn.execute(update(nodes).where(nodes.c.id == node_id).values(**values))


def backup(conn: Connection, node_ids: list[int], cost: float, visits: int) -> None:
    """Backpropagation (eq. 13): add ``visits`` and ``cost`` to every node on the path."""
    conn.execute(
        update(nodes)
        .where(nodes.c.id.in_(node_ids))
        .values(visits=nodes.c.visits + visits, cost_sum=nodes.c.cost_sum + cost)
    )


def run_nodes(conn: Connection, run_id: int) -> list[dict]:
    stmt = select(nodes).where(nodes.c.run_id == run_id).order_by(nodes.c.id)
    return [dict(r) for r in conn.execute(stmt).mappings()]


# ---------------------------------------------------------------- solutions
def insert_solution(conn: Connection, **values: Any) -> bool:
    """Idempotent by ``job_id`` (ON CONFLICT DO NOTHING)."""
    values.setdefault("created_at", time.time())
    for key in ("durations", "residuals"):
        if not isinstance(values.get(key, ""), str):
            values[key] = json.dumps(values[key])
    return insert_ignore(conn, solutions, values, ["job_id"])


def get_solution(conn: Connection, solution_id: int) -> dict:
    row = conn.execute(select(solutions).where(solutions.c.id == solution_id)).mappings().first()
    if row is None:
        raise StoreError(f"unknown solution {solution_id}")
    return dict(row)
