"""The pruning audit's rows: ``audits`` (one per audit) and ``audit_verdicts`` (one per
sampled pruned prefix and its TO job). ``coordinator.owners.audit`` decides what they
say; these functions only read and write them in the caller's transaction."""

from __future__ import annotations

import time
from typing import Any

from sqlalchemy import Connection, func, select, update

from locoman.common.statuses import NodeStatus
from locoman.coordinator.store.job_rows import fail_jobs
from locoman.coordinator.store.schema import audit_verdicts, audits, jobs, nodes

#: the columns a verdict row shares with ``solutions`` (``columns.solution_columns``)
VERDICT_COLUMNS = frozenset(c.name for c in audit_verdicts.c)


def pruned_rows(conn: Connection, run_id: int) -> list[dict]:
    """(id, mode, prefix) of the run's infeasible nodes whose parent holds kinematic
    configurations, in node-id order."""
    parent = nodes.alias("parent")
    rows = conn.execute(
        select(nodes.c.id, nodes.c.mode, nodes.c.prefix)
        .join(parent, nodes.c.parent_id == parent.c.id)
        .where(
            nodes.c.run_id == run_id,
            nodes.c.status == NodeStatus.INFEASIBLE,
            parent.c.configurations.is_not(None),
        )
        .order_by(nodes.c.id)
    ).mappings()
    return [dict(r) for r in rows]


def insert_audit(conn: Connection, **values: Any) -> int:
    return int(conn.execute(audits.insert().values(**values).returning(audits.c.id)).scalar_one())


def insert_verdict(conn: Connection, audit_id: int, node_id: int, job_id: int, prefix: str):
    """The empty verdict row of one sampled prefix and its job."""
    conn.execute(
        audit_verdicts.insert().values(
            audit_id=audit_id, node_id=node_id, job_id=job_id, prefix=prefix
        )
    )


def get_audit(conn: Connection, audit_id: int) -> dict | None:
    row = conn.execute(select(audits).where(audits.c.id == audit_id)).mappings().first()
    return None if row is None else dict(row)


def unanswered(conn: Connection, audit_id: int) -> list[tuple[int, bytes]]:
    """(job id, the pruned node's parent's configurations blob) of each verdict not in."""
    parent = nodes.alias("parent")
    rows = conn.execute(
        select(audit_verdicts.c.job_id, parent.c.configurations)
        .join(nodes, nodes.c.id == audit_verdicts.c.node_id)
        .join(parent, parent.c.id == nodes.c.parent_id)
        .where(audit_verdicts.c.audit_id == audit_id, audit_verdicts.c.verdict.is_(None))
    ).all()
    return [(job_id, blob) for job_id, blob in rows]


def set_status(conn: Connection, audit_id: int, status: str, **values: Any) -> None:
    conn.execute(
        update(audits)
        .where(audits.c.id == audit_id)
        .values(status=status, finished_at=time.time(), **values)
    )


def stop(conn: Connection, audit_id: int, running: str, stopped: str, reason: str) -> None:
    """A ``running`` audit ``stopped`` with ``reason``, its open jobs failed."""
    conn.execute(
        update(audits)
        .where(audits.c.id == audit_id, audits.c.status == running)
        .values(status=stopped, reason=reason, finished_at=time.time())
    )
    fail_jobs(conn, reason, jobs.c.audit_id == audit_id)


def write_verdict(conn: Connection, job_id: int, **values: Any) -> bool:
    """The verdict of ``job_id``'s row, once; False if it was already in."""
    res = conn.execute(
        update(audit_verdicts)
        .where(audit_verdicts.c.job_id == job_id, audit_verdicts.c.verdict.is_(None))
        .values(finished_at=time.time(), **values)
    )
    return res.rowcount == 1


def verdict_counts(conn: Connection, audit_id: int) -> tuple[dict[str | None, int], float]:
    """Rows per verdict (None: pending) and the TO solver time they took."""
    counts = dict(
        conn.execute(
            select(audit_verdicts.c.verdict, func.count())
            .where(audit_verdicts.c.audit_id == audit_id)
            .group_by(audit_verdicts.c.verdict)
        ).all()
    )
    solve = conn.execute(
        select(func.sum(audit_verdicts.c.solve_time_s)).where(audit_verdicts.c.audit_id == audit_id)
    ).scalar()
    return counts, solve or 0.0


def verdict_rows(conn: Connection, audit_id: int) -> list[dict]:
    """The verdict rows of an audit (without trajectories), in job order."""
    cols = [c for c in audit_verdicts.c if c.name != "trajectory"]
    rows = conn.execute(
        select(*cols).where(audit_verdicts.c.audit_id == audit_id).order_by(audit_verdicts.c.job_id)
    ).mappings()
    return [dict(r) for r in rows]


def latest(conn: Connection, run_id: int, status: str) -> int | None:
    """The id of the run's newest audit in ``status``, or None."""
    return conn.execute(
        select(audits.c.id)
        .where(audits.c.run_id == run_id, audits.c.status == status)
        .order_by(audits.c.id.desc())
        .limit(1)
    ).scalar()
