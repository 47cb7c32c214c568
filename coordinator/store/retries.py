"""The queries behind the TO retry rules (``coordinator.search.retry``): siblings, their
solutions, whether a node was retried, and a guess's trajectory and prefix."""

from __future__ import annotations

import logging

from sqlalchemy import Connection, and_, exists, select

from locoman.common.clitools import one_line
from locoman.common.errors import DecodeError, TrajectoryError
from locoman.common.trajectory import Trajectory
from locoman.coordinator.store import codec
from locoman.coordinator.store.schema import jobs, nodes, solutions

log = logging.getLogger("locoman.retry")


def solution_of_job(conn: Connection, job_id: int) -> int | None:
    """The ``solutions`` row id the TO job ``job_id`` wrote, or None."""
    return conn.execute(select(solutions.c.id).where(solutions.c.job_id == job_id)).scalar()


def best_sibling(conn: Connection, run_id: int, parent_id: int, node_id: int) -> int | None:
    """The validated solution of lowest J_TO among ``node_id``'s siblings, or None."""
    q = (
        select(solutions.c.id)
        .join(nodes, nodes.c.id == solutions.c.node_id)
        .where(
            nodes.c.run_id == run_id,
            nodes.c.parent_id == parent_id,
            nodes.c.id != node_id,
            solutions.c.validated,
        )
        .order_by(solutions.c.j_to, solutions.c.id)
        .limit(1)
    )
    return conn.execute(q).scalar()


def retried(conn: Connection, node_id: int) -> bool:
    """Whether ``node_id`` already has a retry job (of any status)."""
    q = select(jobs.c.id).where(jobs.c.node_id == node_id, jobs.c.guess_id.is_not(None))
    return conn.execute(q.limit(1)).first() is not None


def waiting_siblings(
    conn: Connection, run_id: int, parent_id: int, node_id: int
) -> list[tuple[int, str]]:
    """(node id, prefix) of ``node_id``'s siblings whose solves all failed, not retried."""
    solved = exists().where(solutions.c.node_id == nodes.c.id)
    good = exists().where(and_(solutions.c.node_id == nodes.c.id, solutions.c.validated))
    again = exists().where(and_(jobs.c.node_id == nodes.c.id, jobs.c.guess_id.is_not(None)))
    q = (
        select(nodes.c.id, nodes.c.prefix)
        .where(
            nodes.c.run_id == run_id,
            nodes.c.parent_id == parent_id,
            nodes.c.id != node_id,
            nodes.c.goal,
            solved,
            ~good,
            ~again,
        )
        .order_by(nodes.c.id)
    )
    return [(r.id, r.prefix) for r in conn.execute(q)]


def guess_trajectory(conn: Connection, solution_id: int) -> Trajectory | None:
    """The trajectory of solution ``solution_id`` (the guess of a retry), or None: then
    the retry is solved from the node's own configurations (a blob that does not decode
    is one warning line, never a lost job)."""
    blob = conn.execute(
        select(solutions.c.trajectory).where(solutions.c.id == solution_id)
    ).scalar()
    if blob is None:
        return None
    try:
        return codec.decode_trajectory(blob)
    except (DecodeError, TrajectoryError) as exc:
        log.warning("retry: solution %d's trajectory is unusable as a guess: %s", solution_id,
                    one_line(exc))  # fmt: skip
        return None


def solution_prefix(conn: Connection, solution_id: int) -> str | None:
    """The prefix text of the node that solution ``solution_id`` solved."""
    q = (
        select(nodes.c.prefix)
        .join(solutions, solutions.c.node_id == nodes.c.id)
        .where(solutions.c.id == solution_id)
    )
    return conn.execute(q).scalar()
