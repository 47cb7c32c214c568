"""The recorded answers of a search database, as a ``common.trace_file.Trace``.

* ``nodes``: every expanded node (``kin_job_id`` set, a verdict recorded) gives the
  ``KinematicResult`` of its prefix (``kin_status`` as ``status``, ``configurations``
  through the codec) and its ``depth``;
* ``solutions`` joined to ``nodes`` (the prefix) and ``jobs`` (``guess_id``: a retry)
  give the ``TrajectoryResult``s of a prefix's TO jobs (``trajectory`` through the codec).

Rows are read in id order, of every run or of one: the first recorded kinematic answer of
a prefix is the one kept, every TO answer is kept in order. Every result says
``solver = "replay"``: a trace's answers are replayed, never solved.
"""

from __future__ import annotations

import json

from sqlalchemy import Connection, select

from locoman.common.errors import DecodeError, StoreError, TrajectoryError
from locoman.common.results import INFEASIBLE_COST, KinematicResult, TrajectoryResult
from locoman.common.trace_file import ToRecord, Trace
from locoman.coordinator.store import codec
from locoman.coordinator.store.run_rows import get_run
from locoman.coordinator.store.schema import jobs, nodes, solutions

SOLVER = "replay"


def read_trace(conn: Connection, run_id: int | None = None, source: str = "") -> Trace:
    """The trace of run ``run_id`` (every run when None); ``StoreError`` for an unknown
    run or a row the codec cannot read."""
    if run_id is not None:
        get_run(conn, run_id)
    kin_q = select(nodes).where(nodes.c.kin_job_id.is_not(None), nodes.c.feasible.is_not(None))
    to_q = (
        select(
            solutions,
            nodes.c.prefix,
            nodes.c.depth,
            jobs.c.guess_id.is_not(None).label("retry"),
        )
        .join(nodes, nodes.c.id == solutions.c.node_id)
        .join(jobs, jobs.c.id == solutions.c.job_id)
    )
    if run_id is not None:
        kin_q = kin_q.where(nodes.c.run_id == run_id)
        to_q = to_q.where(nodes.c.run_id == run_id)
    kin: dict[str, KinematicResult] = {}
    kin_depth: dict[str, int] = {}
    to: dict[str, list[ToRecord]] = {}
    to_depth: dict[str, int] = {}
    try:
        for r in conn.execute(kin_q.order_by(nodes.c.id)).mappings():
            if r["prefix"] not in kin:
                kin[r["prefix"]] = _kin_result(r)
                kin_depth[r["prefix"]] = int(r["depth"])
        for r in conn.execute(to_q.order_by(solutions.c.id)).mappings():
            to.setdefault(r["prefix"], []).append(ToRecord(_to_result(r), bool(r["retry"])))
            to_depth[r["prefix"]] = int(r["depth"])
    except (DecodeError, TrajectoryError, ValueError) as exc:
        raise StoreError(f"a bad recorded row ({exc})") from None
    return Trace(
        kin=kin,
        to={p: tuple(records) for p, records in to.items()},
        kin_depth=kin_depth,
        to_depth=to_depth,
        source=source,
    )


def _kin_result(r) -> KinematicResult:
    blob = r["configurations"]
    return KinematicResult(
        feasible=bool(r["feasible"]),
        j_kin=INFEASIBLE_COST if r["j_kin"] is None else float(r["j_kin"]),
        configurations=codec.decode_configurations(blob) if blob else (),
        solve_time_s=float(r["solve_time_s"] or 0.0),
        iterations=int(r["iterations"] or 0),
        status=r["kin_status"] or "",
        max_violation=float(r["max_violation"] or 0.0),
        reason=r["reason"],
        attempts=int(r["attempts"] or 1),
        warm=bool(r["warm"]),
        residuals=json.loads(r["residuals"] or "{}"),
        solver=SOLVER,
    )


def _to_result(r) -> TrajectoryResult:
    blob = r["trajectory"]
    nan = float("nan")
    return TrajectoryResult(
        validated=bool(r["validated"]),
        valid=bool(r["valid"]),
        j_res=nan if r["j_res"] is None else float(r["j_res"]),
        j_jerk=nan if r["j_jerk"] is None else float(r["j_jerk"]),
        durations=[float(x) for x in json.loads(r["durations"] or "[]")],
        trajectory=codec.decode_trajectory(blob) if blob else None,
        solve_time_s=float(r["solve_time_s"] or 0.0),
        iterations=int(r["iterations"] or 0),
        status=r["status"] or "",
        residuals=json.loads(r["residuals"] or "{}"),
        failures=list(json.loads(r["failures"] or "[]")),
        timings=json.loads(r["timings"] or "{}"),
        j_to=None if r["j_to"] is None else float(r["j_to"]),
        solver=SOLVER,
    )
