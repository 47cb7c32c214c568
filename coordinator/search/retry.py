"""A second TO solve for a goal sequence whose first one failed, from a sibling's solution.

*Siblings* are goal nodes of one run with the same parent: they share c_0..c_{K-1}
and differ in the goal mode c_K (which foot the robot ends on, whether a lifted foot
comes down as the box lands). Problem (10) starts from the node's own kinematic
configurations (eq. 8), and that interpolated warm start stalls on some goal modes
whose sibling converged. The same solve seeded with the sibling's trajectory
(``workers.trajopt.guess``) converges. 2026-12-22, scenario 2: four such stalled
throws were solved in 8–14 s each.

Rules (beyond the paper, which solves every goal prefix once):

* A node's TO job is a *retry* when its row names ``jobs.guess_id``, the sibling
  solution whose trajectory travels in the ``Job`` as ``guess``.
* When a TO result of node v validates, every sibling of v whose solves have all
  failed, and which was never retried, gets a retry seeded with v's solution.
* When the first solve of a node fails and a sibling has already validated, the node
  gets its retry at once, seeded with the validated sibling of lowest J_TO.
* A node is retried at most once. A retry that fails seeds nothing. Its failure
  does not count twice in the tree.

A retry's result replaces the node's J_TO in the tree (``Search.record_retry``) and is
one more ``solutions`` row of the node. The shared result cache keys it by the
node's prefix *and* the guess's prefix (``cache_prefix``).
"""

from __future__ import annotations

import logging

from sqlalchemy import Connection, and_, exists, select

from common.clitools import one_line
from common.errors import DecodeError, TrajectoryError
from common.trajectory import Trajectory
from coordinator.store import codec
from coordinator.store.schema import jobs, nodes, solutions

log = logging.getLogger("locoman.retry")

#: joins a node's prefix and its guess's prefix in the cache key
GUESS_MARK = " <= "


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


def cache_prefix(conn: Connection, job: dict) -> str:
    """The prefix text of ``job``'s cache key: its own, and for a retry also its guess's
    (``GUESS_MARK``): the guess is another input of the solve."""
    guess = job.get("guess_id")
    if guess is None:
        return job["prefix"]
    q = (
        select(nodes.c.prefix)
        .join(solutions, solutions.c.node_id == nodes.c.id)
        .where(solutions.c.id == guess)
    )
    return f"{job['prefix']}{GUESS_MARK}{conn.execute(q).scalar()}"
