"""A recorded search read back, read-only, for the ``replay`` test solver.

``Trace.open(path)`` reads a search database written by the coordinator (SQLite, opened
with ``mode=ro``: nothing is ever written) through the public columns of its schema
(docs/architecture.md, "The database"):

* ``nodes``: every expanded node (``kin_job_id`` set) gives the ``KinematicResult`` of its
  prefix — ``feasible``, ``j_kin``, ``configurations`` (msgpack, the wire's numpy
  encoding), ``solve_time_s``, ``iterations``, ``kin_status``, ``max_violation``,
  ``reason``, ``attempts``, ``warm``, ``residuals``, and ``depth``;
* ``solutions`` joined to ``nodes`` (the prefix) and ``jobs`` (``guess_id``: a retry)
  gives the ``TrajectoryResult`` of a TO job — ``validated``, ``valid``, ``j_res``,
  ``j_jerk``, ``j_to``, ``durations``, ``trajectory`` (the file contract's arrays,
  msgpack), ``solve_time_s``, ``iterations``, ``status``, ``residuals``, ``failures``,
  ``timings``.

Workers never import the coordinator's store: this module decodes the two blob columns
itself with ``common.wire`` (the store's codec does the same). Every run of the database
is read; the first recorded answer (lowest id) of a prefix is the one replayed. Reading
is done once, at ``open``; the trace is then plain immutable data shared by threads.
"""

from __future__ import annotations

import json
import sqlite3
from dataclasses import dataclass, field
from pathlib import Path

import msgpack

from locoman.common import wire
from locoman.common.errors import DecodeError, SolverError, TrajectoryError
from locoman.common.results import INFEASIBLE_COST, KinematicResult, TrajectoryResult
from locoman.common.trajectory import Trajectory

KIN_COLUMNS = (
    "prefix",
    "depth",
    "feasible",
    "j_kin",
    "configurations",
    "solve_time_s",
    "iterations",
    "kin_status",
    "max_violation",
    "reason",
    "attempts",
    "warm",
    "residuals",
)
TO_COLUMNS = (
    "validated",
    "valid",
    "j_res",
    "j_jerk",
    "j_to",
    "durations",
    "trajectory",
    "solve_time_s",
    "iterations",
    "status",
    "residuals",
    "failures",
    "timings",
)
REQUIRED = {
    "nodes": set(KIN_COLUMNS) | {"id", "kin_job_id"},
    "solutions": set(TO_COLUMNS) | {"id", "node_id", "job_id"},
    "jobs": {"id", "guess_id"},
}


@dataclass(frozen=True)
class ToRecord:
    """One recorded TO answer; ``retry``: its job carried a sibling's guess."""

    result: TrajectoryResult
    retry: bool


@dataclass
class Trace:
    """The recorded answers of a search database, by prefix text and by depth."""

    path: Path
    kin: dict[str, KinematicResult] = field(default_factory=dict)
    to: dict[str, list[ToRecord]] = field(default_factory=dict)
    kin_depth: dict[str, int] = field(default_factory=dict)
    to_depth: dict[str, int] = field(default_factory=dict)

    @classmethod
    def open(cls, path: str | Path) -> Trace:
        """Read ``path``; ``SolverError`` (one line) when it is missing or not a locoman DB."""
        p = Path(path)
        if not p.is_file():
            raise SolverError(f"replay trace {str(p)!r}: no such file")
        try:
            conn = sqlite3.connect(f"{p.resolve().as_uri()}?mode=ro", uri=True)
        except sqlite3.Error as exc:
            raise SolverError(f"replay trace {str(p)!r}: cannot open ({exc})") from None
        try:
            _check_schema(conn, p)
            trace = cls(path=p)
            trace._read(conn)
        except sqlite3.DatabaseError as exc:
            raise SolverError(f"replay trace {str(p)!r}: not a locoman database ({exc})") from None
        except (DecodeError, TrajectoryError, ValueError) as exc:
            raise SolverError(f"replay trace {str(p)!r}: a bad recorded row ({exc})") from None
        finally:
            conn.close()
        if not trace.kin:
            raise SolverError(f"replay trace {str(p)!r}: records no expanded node")
        return trace

    def _read(self, conn: sqlite3.Connection) -> None:
        rows = conn.execute(
            f"SELECT {', '.join(KIN_COLUMNS)} FROM nodes "
            "WHERE kin_job_id IS NOT NULL AND feasible IS NOT NULL ORDER BY id"
        )
        for row in rows:
            r = dict(zip(KIN_COLUMNS, row, strict=True))
            if r["prefix"] in self.kin:
                continue
            self.kin[r["prefix"]] = _kin_result(r)
            self.kin_depth[r["prefix"]] = int(r["depth"])
        cols = ", ".join(f"s.{c}" for c in TO_COLUMNS)
        rows = conn.execute(
            f"SELECT n.prefix, n.depth, j.guess_id IS NOT NULL, {cols} FROM solutions s "
            "JOIN nodes n ON n.id = s.node_id JOIN jobs j ON j.id = s.job_id ORDER BY s.id"
        )
        for prefix, depth, retry, *values in rows:
            r = dict(zip(TO_COLUMNS, values, strict=True))
            self.to.setdefault(prefix, []).append(ToRecord(_to_result(r), bool(retry)))
            self.to_depth[prefix] = int(depth)

    def prefixes(self, kind: str, depth: int) -> list[str]:
        """The recorded prefixes of ``kind`` ('kin' or 'to') at ``depth``, sorted."""
        depths = self.kin_depth if kind == "kin" else self.to_depth
        return sorted(p for p, d in depths.items() if d == depth)


def _check_schema(conn: sqlite3.Connection, path: Path) -> None:
    for table, needed in REQUIRED.items():
        have = {row[1] for row in conn.execute(f"PRAGMA table_info({table})")}
        if not have:
            raise SolverError(f"replay trace {str(path)!r}: not a locoman database (no {table})")
        missing = sorted(needed - have)
        if missing:
            raise SolverError(
                f"replay trace {str(path)!r}: table {table} lacks {', '.join(missing)}"
            )


def _unpack(blob: bytes, what: str):
    try:
        return msgpack.unpackb(bytes(blob), raw=False)
    except Exception as exc:
        raise DecodeError(f"{what} blob: {exc or type(exc).__name__}") from None


def _kin_result(r: dict) -> KinematicResult:
    blob = r["configurations"]
    configs = wire.check_configs(_unpack(blob, "configurations"), "configurations") if blob else ()
    return KinematicResult(
        feasible=bool(r["feasible"]),
        j_kin=INFEASIBLE_COST if r["j_kin"] is None else float(r["j_kin"]),
        configurations=configs,
        solve_time_s=float(r["solve_time_s"] or 0.0),
        iterations=int(r["iterations"] or 0),
        status=r["kin_status"] or "",
        max_violation=float(r["max_violation"] or 0.0),
        reason=r["reason"],
        attempts=int(r["attempts"] or 1),
        warm=bool(r["warm"]),
        residuals=json.loads(r["residuals"] or "{}"),
        solver="replay",
    )


def _to_result(r: dict) -> TrajectoryResult:
    blob = r["trajectory"]
    trajectory = (
        Trajectory.from_arrays(wire.check_arrays(_unpack(blob, "trajectory"), "trajectory"))
        if blob
        else None
    )
    nan = float("nan")
    return TrajectoryResult(
        validated=bool(r["validated"]),
        valid=bool(r["valid"]),
        j_res=nan if r["j_res"] is None else float(r["j_res"]),
        j_jerk=nan if r["j_jerk"] is None else float(r["j_jerk"]),
        durations=[float(x) for x in json.loads(r["durations"] or "[]")],
        trajectory=trajectory,
        solve_time_s=float(r["solve_time_s"] or 0.0),
        iterations=int(r["iterations"] or 0),
        status=r["status"] or "",
        residuals=json.loads(r["residuals"] or "{}"),
        failures=list(json.loads(r["failures"] or "[]")),
        timings=json.loads(r["timings"] or "{}"),
        j_to=None if r["j_to"] is None else float(r["j_to"]),
        solver="replay",
    )
