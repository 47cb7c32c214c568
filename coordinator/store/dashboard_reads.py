"""The dashboard's queries: every run of a database in one pass, when each TO solve of a
run returned, and its first validated solution.

``coordinator.dashboard`` builds its views from these and from ``reads`` (the tree per
depth, solve times, solutions); all of them run on a read-only connection
(``db.open_reader``).
"""

from __future__ import annotations

from sqlalchemy import Connection, case, func, select

from locoman.common.statuses import NodeStatus
from locoman.coordinator.store.schema import nodes, runs, solutions

#: the ``runs`` columns a run list shows (the scenario text carries its ``[search]`` rules)
RUN_COLUMNS = (
    "id", "scenario", "scenario_text", "status", "reason", "iterations", "iterations_done",
    "depth", "beta", "seed", "use_cache", "simulate", "created_at", "started_at", "finished_at",
)  # fmt: skip


def run_rows(conn: Connection) -> list[dict]:
    """Every run, newest first: its ``RUN_COLUMNS`` and ``feasible``, ``pruned`` (nodes
    infeasible by (8)), ``solutions`` (TO solves returned), ``validated`` and
    ``first_validated_at`` (Unix time [s] of its first validated solution, or None)."""
    node_counts = (
        select(
            nodes.c.run_id,
            func.sum(case((nodes.c.status == NodeStatus.FEASIBLE, 1), else_=0)).label("feasible"),
            func.sum(case((nodes.c.status == NodeStatus.INFEASIBLE, 1), else_=0)).label("pruned"),
        )
        .group_by(nodes.c.run_id)
        .subquery()
    )
    sol_counts = (
        select(
            solutions.c.run_id,
            func.count().label("solutions"),
            func.sum(case((solutions.c.validated, 1), else_=0)).label("validated"),
            func.min(case((solutions.c.validated, solutions.c.created_at), else_=None)).label(
                "first_validated_at"
            ),
        )
        .group_by(solutions.c.run_id)
        .subquery()
    )
    stmt = (
        select(
            *(runs.c[name] for name in RUN_COLUMNS),
            node_counts.c.feasible,
            node_counts.c.pruned,
            sol_counts.c.solutions,
            sol_counts.c.validated,
            sol_counts.c.first_validated_at,
        )
        .outerjoin(node_counts, node_counts.c.run_id == runs.c.id)
        .outerjoin(sol_counts, sol_counts.c.run_id == runs.c.id)
        .order_by(runs.c.id.desc())
    )
    out = []
    for row in conn.execute(stmt).mappings():
        r = dict(row)
        for key in ("feasible", "pruned", "solutions", "validated"):
            r[key] = int(r[key] or 0)
        out.append(r)
    return out


def solve_returns(conn: Connection, run_id: int) -> list[tuple[float, bool]]:
    """(``created_at`` [s, Unix time], ``validated``) of every TO solve of the run, in the
    order they returned: the discovery curve."""
    stmt = (
        select(solutions.c.created_at, solutions.c.validated)
        .where(solutions.c.run_id == run_id)
        .order_by(solutions.c.created_at, solutions.c.id)
    )
    return [(float(t), bool(v)) for t, v in conn.execute(stmt).all()]


def first_validated_at(conn: Connection, run_id: int) -> float | None:
    """Unix time [s] of the run's first validated solution (None: none yet)."""
    stmt = select(func.min(solutions.c.created_at)).where(
        solutions.c.run_id == run_id, solutions.c.validated
    )
    first = conn.execute(stmt).scalar()
    return None if first is None else float(first)
