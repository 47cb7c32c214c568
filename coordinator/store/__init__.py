"""Repository functions over the search tables (``coordinator.store.schema``), SQLAlchemy Core.

The caller owns the connection: every function takes a ``Connection`` that is inside a
transaction (``with engine.begin() as conn``). Status values are the ``StrEnum``s of
``common.statuses``. Results are recorded idempotently by job
id: a job leaves ``queued``/``leased`` exactly once (conditional UPDATE) and a solution
row is ``INSERT ... ON CONFLICT (job_id) DO NOTHING``. Engines live in
``coordinator.store.db``; the names below are re-exported for the callers of this module.
"""

from __future__ import annotations

import time
from typing import Any

from sqlalchemy import Connection, Table, bindparam, insert, select, update

from common.errors import StoreError
from common.statuses import ACTIVE_JOB, JobStatus, RunStatus
from coordinator.store.db import (  # noqa: F401 - re-exported
    DEFAULT_DB,
    create_schema,
    db_url,
    make_engine,
    open_reader,
    open_store,
)
from coordinator.store.schema import (  # noqa: F401 - re-exported
    RUN_STATUSES,
    SCHEMA_VERSION,
    jobs,
    metadata,
    nodes,
    result_cache,
    runs,
    simulations,
    solutions,
    workers,
)

ACTIVE = ACTIVE_JOB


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
    use_cache: bool = True,
    simulate: bool = False,
) -> int:
    """A ``queued`` run; the coordinator picks it up (``locoman submit`` writes this row).
    ``use_cache`` False (``--no-cache``): the run neither reads nor writes ``result_cache``;
    ``simulate`` (``--simulate``): every validated solution gets a sim job."""
    row = conn.execute(
        insert(runs)
        .values(
            scenario=scenario,
            scenario_text=scenario_text,
            iterations=iterations,
            depth=depth,
            beta=beta,
            seed=seed,
            use_cache=use_cache,
            simulate=simulate,
            status=RunStatus.QUEUED,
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


def fail_run(conn: Connection, run_id: int, reason: str) -> None:
    """A run that cannot start (or go on): ``failed`` with its reason, its jobs closed."""
    update_run(conn, run_id, status=RunStatus.FAILED, reason=reason, finished_at=time.time())
    fail_jobs(conn, reason, jobs.c.run_id == run_id)


# ---------------------------------------------------------------- jobs
def insert_job(
    conn: Connection,
    run_id: int,
    node_id: int,
    kind: str,
    prefix: str,
    audit_id: int | None = None,
    guess_id: int | None = None,
    solution_id: int | None = None,
) -> dict:
    """A ``queued`` job (of a pruning audit with ``audit_id``; a TO retry seeded with the
    solution ``guess_id``; a sim job rolling out the solution ``solution_id``); returns
    its row."""
    row = conn.execute(
        insert(jobs)
        .values(
            run_id=run_id,
            node_id=node_id,
            kind=kind,
            prefix=prefix,
            audit_id=audit_id,
            guess_id=guess_id,
            solution_id=solution_id,
            status=JobStatus.QUEUED,
            attempts=0,
            created_at=time.time(),
        )
        .returning(*jobs.c)
    )
    return dict(row.mappings().one())


def lease_job(conn: Connection, job_id: int, worker: str, lease_until: float) -> bool:
    """queued -> leased to ``worker`` (attempts + 1); False if the job was not queued."""
    res = conn.execute(
        update(jobs)
        .where(jobs.c.id == job_id, jobs.c.status == JobStatus.QUEUED)
        .values(
            status=JobStatus.LEASED,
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
        .values(status=JobStatus.QUEUED, worker=None, lease_until=None, error=error)
    )
    return res.rowcount == 1


def finish_job(
    conn: Connection,
    job_id: int,
    status: str,
    solve_time_s: float | None = None,
    error: str | None = None,
    child_id: int | None = None,
    cached: bool = False,
) -> bool:
    """Active -> ``done``/``failed`` exactly once: False for a duplicate or late result.
    ``cached``: done from ``result_cache`` (``coordinator.store.cache``), never sent to a worker."""
    values: dict[str, Any] = {"status": status, "finished_at": time.time(), "lease_until": None}
    if cached:
        values["cached"] = True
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


def active_jobs(
    conn: Connection, run_id: int | None = None, audit_id: int | None = None
) -> list[dict]:
    """Queued and leased jobs: all, a run's own (its search, no audit's), or an audit's."""
    stmt = select(jobs).where(jobs.c.status.in_(ACTIVE)).order_by(jobs.c.id)
    if run_id is not None:
        stmt = stmt.where(jobs.c.run_id == run_id, jobs.c.audit_id.is_(None))
    if audit_id is not None:
        stmt = stmt.where(jobs.c.audit_id == audit_id)
    return [dict(r) for r in conn.execute(stmt).mappings()]


def fail_jobs(conn: Connection, reason: str, which: Any) -> None:
    """Every open job matching ``which`` (a run's, an audit's) ``failed`` with ``reason``."""
    conn.execute(
        update(jobs)
        .where(which, jobs.c.status.in_(ACTIVE))
        .values(status=JobStatus.FAILED, error=reason, finished_at=time.time(), lease_until=None)
    )


def requeue_all_leased(conn: Connection) -> int:
    """Coordinator restart: every leased job goes back to queued (its worker is unknown)."""
    res = conn.execute(
        update(jobs)
        .where(jobs.c.status == JobStatus.LEASED)
        .values(
            status=JobStatus.QUEUED, worker=None, lease_until=None, error="coordinator restarted"
        )
    )
    return res.rowcount


# ---------------------------------------------------------------- nodes
def insert_node(conn: Connection, **values: Any) -> int:
    values.setdefault("created_at", time.time())
    return int(conn.execute(insert(nodes).values(**values).returning(nodes.c.id)).scalar_one())


def update_node(conn: Connection, node_id: int, **values: Any) -> None:
    conn.execute(update(nodes).where(nodes.c.id == node_id).values(**values))


def backpropagate(conn: Connection, stats: list[tuple[int, int, float]]) -> None:
    """Backpropagation (eq. 13) written: (node id, visits, cost_sum) of each node on the
    path, as the tree computed them (the tree is the one place that adds them up)."""
    if stats:
        conn.execute(
            update(nodes)
            .where(nodes.c.id == bindparam("node"))
            .values(visits=bindparam("visits"), cost_sum=bindparam("cost_sum")),
            [{"node": i, "visits": v, "cost_sum": c} for i, v, c in stats],
        )


def run_nodes(conn: Connection, run_id: int) -> list[dict]:
    stmt = select(nodes).where(nodes.c.run_id == run_id).order_by(nodes.c.id)
    return [dict(r) for r in conn.execute(stmt).mappings()]


# ---------------------------------------------------------------- solutions
def insert_solution(conn: Connection, **values: Any) -> bool:
    """Idempotent by ``job_id`` (ON CONFLICT DO NOTHING); JSON columns as text already."""
    values.setdefault("created_at", time.time())
    return insert_ignore(conn, solutions, values, ["job_id"])


# ---------------------------------------------------------------- simulations
def insert_simulation(conn: Connection, solution_id: int, executed: bool, **values: Any) -> bool:
    """A sim job's rollout, idempotent by ``job_id``, and its verdict on the solution
    (``solutions.executed``); False if the job's row was already written."""
    values.setdefault("created_at", time.time())
    row = dict(values, solution_id=solution_id, executed=executed)
    if not insert_ignore(conn, simulations, row, ["job_id"]):
        return False
    conn.execute(update(solutions).where(solutions.c.id == solution_id).values(executed=executed))
    return True


def get_job(conn: Connection, job_id: int) -> dict:
    row = conn.execute(select(jobs).where(jobs.c.id == job_id)).mappings().first()
    if row is None:
        raise StoreError(f"unknown job {job_id}")
    return dict(row)


def get_solution(conn: Connection, solution_id: int) -> dict:
    row = conn.execute(select(solutions).where(solutions.c.id == solution_id)).mappings().first()
    if row is None:
        raise StoreError(f"unknown solution {solution_id}")
    return dict(row)
