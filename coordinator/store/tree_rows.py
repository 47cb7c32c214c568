"""The tree's rows: ``nodes``, and the ``solutions`` and ``simulations`` of its goal nodes.

Backpropagation is written as the tree computed it (``coordinator.search``): the store
never adds costs up. A solution row is idempotent by ``job_id`` and so is a rollout's.
``write_child`` writes everything the end of one kin job changed, in one call. The
statements of every result are prepared (``coordinator.store.prepared``).
"""

from __future__ import annotations

import time
from typing import Any

from sqlalchemy import Connection, bindparam, select, update

from locoman.common.errors import StoreError
from locoman.common.results import KinematicResult
from locoman.common.statuses import JobKind
from locoman.coordinator.search.tree import Recorded
from locoman.coordinator.store import codec
from locoman.coordinator.store.columns import kin_columns
from locoman.coordinator.store.conflict import insert_ignore
from locoman.coordinator.store.job_rows import JobRow, insert_job, set_job_child
from locoman.coordinator.store.prepared import Prepared, insert_all, update_by
from locoman.coordinator.store.run_rows import update_run
from locoman.coordinator.store.schema import nodes, simulations, solutions


def write_child(
    conn: Connection,
    run_id: int,
    job: JobRow,
    rec: Recorded,
    run: dict[str, Any],
    result: KinematicResult | None = None,
) -> tuple[int, list[JobRow]]:
    """Write what the tree decided at the end of kin job ``job`` (``rec``): the child node
    (with ``result``'s columns; None for a job failed for good), the path's visits and
    costs, the run's counters ``run`` (and the generator's state after a draw), the job's
    child, the child's TO job when it reached the goal, the nodes now exhausted. The
    child's node id and the job rows it queued."""
    values: dict[str, Any] = dict(rec.row or {}, run_id=run_id, kin_job_id=job.id)
    if result is not None:
        configurations = rec.node.configurations
        values |= kin_columns(result)
        values["j_kin"] = rec.node.j_kin
        values["configurations"] = (
            codec.encode_configurations(configurations) if configurations else None
        )
    node_id = insert_node(conn, **values)
    backpropagate(conn, [(n.id, n.visits, n.cost_sum) for n in rec.path])
    update_run(conn, run_id, **run)
    if rec.rng_state is not None:
        update_run(conn, run_id, rng_state=rec.rng_state)
    set_job_child(conn, job.id, node_id)
    new = []
    if rec.queue_to:
        new.append(insert_job(conn, run_id, node_id, JobKind.TO, job.prefix))
    mark_exhausted(conn, [n.id for n in rec.exhausted])
    return node_id, new


def insert_node(conn: Connection, **values: Any) -> int:
    values.setdefault("created_at", time.time())
    return insert_all(conn, nodes, values)


def update_node(conn: Connection, node_id: int, **values: Any) -> None:
    update_by(conn, nodes, "id", node_id, **values)


_BACKPROPAGATE = Prepared(
    update(nodes)
    .where(nodes.c.id == bindparam("node"))
    .values(visits=bindparam("visits"), cost_sum=bindparam("cost_sum"))
)


def backpropagate(conn: Connection, stats: list[tuple[int, int, float]]) -> None:
    """Backpropagation (eq. 13) written: (node id, visits, cost_sum) of each node on the
    path, as the tree computed them (the tree is the one place that adds them up)."""
    _BACKPROPAGATE.many(conn, [{"node": i, "visits": v, "cost_sum": c} for i, v, c in stats])


def mark_exhausted(conn: Connection, node_ids: list[int]) -> None:
    """Nodes whose every successor is tried and finished (``exhausted``)."""
    for node_id in node_ids:
        update_node(conn, node_id, exhausted=True)


def run_nodes(conn: Connection, run_id: int) -> list[dict]:
    stmt = select(nodes).where(nodes.c.run_id == run_id).order_by(nodes.c.id)
    return [dict(r) for r in conn.execute(stmt).mappings()]


def insert_solution(conn: Connection, **values: Any) -> bool:
    """Idempotent by ``job_id`` (ON CONFLICT DO NOTHING); JSON columns as text already."""
    values.setdefault("created_at", time.time())
    return insert_ignore(conn, solutions, values, ["job_id"])


def get_solution(conn: Connection, solution_id: int) -> dict:
    row = conn.execute(select(solutions).where(solutions.c.id == solution_id)).mappings().first()
    if row is None:
        raise StoreError(f"unknown solution {solution_id}")
    return dict(row)


def insert_simulation(conn: Connection, solution_id: int, executed: bool, **values: Any) -> bool:
    """A sim job's rollout, idempotent by ``job_id``, and its verdict on the solution
    (``solutions.executed``); False if the job's row was already written."""
    values.setdefault("created_at", time.time())
    row = dict(values, solution_id=solution_id, executed=executed)
    if not insert_ignore(conn, simulations, row, ["job_id"]):
        return False
    conn.execute(update(solutions).where(solutions.c.id == solution_id).values(executed=executed))
    return True
