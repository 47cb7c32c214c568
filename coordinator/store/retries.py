"""The queries behind the TO retry rules (``coordinator.search.retry``): siblings, their
solutions, whether a node was retried, and a guess's trajectory and prefix (prepared
statements, ``coordinator.store.prepared``: every TO result asks some of them)."""

from __future__ import annotations

import logging

from sqlalchemy import Connection, and_, bindparam, exists, select

from locoman.common.clitools import one_line
from locoman.common.errors import DecodeError, TrajectoryError
from locoman.common.trajectory import Trajectory
from locoman.coordinator.store import codec
from locoman.coordinator.store.prepared import Prepared
from locoman.coordinator.store.schema import jobs, nodes, solutions

log = logging.getLogger("locoman.retry")


_SOLUTION_OF_JOB = Prepared(select(solutions.c.id).where(solutions.c.job_id == bindparam("job")))
_SIBLING = (
    nodes.c.run_id == bindparam("run"),
    nodes.c.parent_id == bindparam("parent"),
    nodes.c.id != bindparam("node"),
)
_BEST_SIBLING = Prepared(
    select(solutions.c.id)
    .join(nodes, nodes.c.id == solutions.c.node_id)
    .where(*_SIBLING, solutions.c.validated)
    .order_by(solutions.c.j_to, solutions.c.id)
    .limit(1)
)
_RETRIED = Prepared(
    select(jobs.c.id)
    .where(jobs.c.node_id == bindparam("node"), jobs.c.guess_id.is_not(None))
    .limit(1)
)
_WAITING = Prepared(
    select(nodes.c.id, nodes.c.prefix)
    .where(
        *_SIBLING,
        nodes.c.goal,
        exists().where(solutions.c.node_id == nodes.c.id),
        ~exists().where(and_(solutions.c.node_id == nodes.c.id, solutions.c.validated)),
        ~exists().where(and_(jobs.c.node_id == nodes.c.id, jobs.c.guess_id.is_not(None))),
    )
    .order_by(nodes.c.id)
)
_GUESS = Prepared(select(solutions.c.trajectory).where(solutions.c.id == bindparam("solution")))
_SOLUTION_PREFIX = Prepared(
    select(nodes.c.prefix)
    .join(solutions, solutions.c.node_id == nodes.c.id)
    .where(solutions.c.id == bindparam("solution"))
)


def solution_of_job(conn: Connection, job_id: int) -> int | None:
    """The ``solutions`` row id the TO job ``job_id`` wrote, or None."""
    return _SOLUTION_OF_JOB.run(conn, job=job_id).scalar()


def best_sibling(conn: Connection, run_id: int, parent_id: int, node_id: int) -> int | None:
    """The validated solution of lowest J_TO among ``node_id``'s siblings, or None."""
    return _BEST_SIBLING.run(conn, run=run_id, parent=parent_id, node=node_id).scalar()


def retried(conn: Connection, node_id: int) -> bool:
    """Whether ``node_id`` already has a retry job (of any status)."""
    return _RETRIED.run(conn, node=node_id).first() is not None


def waiting_siblings(
    conn: Connection, run_id: int, parent_id: int, node_id: int
) -> list[tuple[int, str]]:
    """(node id, prefix) of ``node_id``'s siblings whose solves all failed, not retried."""
    rows = _WAITING.run(conn, run=run_id, parent=parent_id, node=node_id)
    return [(r[0], r[1]) for r in rows]


def guess_trajectory(conn: Connection, solution_id: int) -> Trajectory | None:
    """The trajectory of solution ``solution_id`` (the guess of a retry), or None: then
    the retry is solved from the node's own configurations (a blob that does not decode
    is one warning line, never a lost job)."""
    blob = _GUESS.run(conn, solution=solution_id).scalar()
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
    return _SOLUTION_PREFIX.run(conn, solution=solution_id).scalar()
