"""The ``replay:TRACE[,speed=X][,seed=S]`` test solver: a recorded real run answers every job.

It measures the job queue and the search with real solve times but no solver: a job is
answered from ``TRACE``, the trace file of a real run (``common.trace_file``, written by
``locoman trace``: workers never touch the database), after sleeping the recorded solve
time divided by ``speed`` (default 1: real time; 30 = thirty times faster).

* ``kin`` job: the recorded answer of the same prefix text gives the ``KinematicResult``
  (verdict, J_kin, configurations, status, solve time).
* ``to`` job: the recorded answer of that prefix gives the ``TrajectoryResult``
  (validated, J_TO, status, trajectory, solve time); a job carrying a sibling's guess
  (a retry) prefers a recorded retry's answer, any other job a first attempt's.
* A prefix the recording never saw (the replayed search took another path) gets a
  recorded answer of the same job kind and depth, drawn by the SHA-256 of
  ``"<seed>:<kind>:<prefix>"`` (deterministic: the same prefix and seed always draw the
  same answer); a drawn trajectory carries the job's mode texts. When nothing of that
  kind and depth was recorded, the answer is a failure after no sleep: infeasible, or not
  validated, with J_kin or J_TO = ``INFEASIBLE_COST``.
* ``sim`` job: the ``instant`` fake's pseudo rollout (``workers.fakes``).

Every result says ``solver = "replay"``, one of ``common.results.FAKE_SOLVERS``: views
show the FAKE banner and the result cache never stores it. The trace is read once per
process and shared by its threads.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from locoman.common.errors import DecodeError, SolverError
from locoman.common.messages import Job, KinResult, Result, ToResult
from locoman.common.results import INFEASIBLE_COST, KinematicResult, TrajectoryResult
from locoman.common.trace_file import ToRecord, Trace

PREFIX = "replay:"
SOLVER = "replay"
_traces: dict[tuple[str, float], Trace] = {}
_lock = threading.Lock()


@dataclass(frozen=True)
class ReplaySpec:
    """A parsed ``replay:`` spec: the ``trace`` file, ``speed`` (> 0) and ``seed`` (>= 0)."""

    trace: str
    speed: float = 1.0
    seed: int = 0


def parse(solver: str) -> ReplaySpec:
    """``replay:TRACE[,speed=X][,seed=S]`` -> the spec; ``SolverError`` naming the bad part."""
    parts = solver[len(PREFIX) :].split(",")
    options: dict[str, str] = {}
    while len(parts) > 1 and "=" in parts[-1]:
        key, value = parts.pop().split("=", 1)
        if key in options or key not in ("speed", "seed"):
            raise SolverError(
                f"--solver {solver!r}: unknown or repeated option {key!r}; "
                "expected replay:TRACE[,speed=X][,seed=S]"
            )
        options[key] = value
    trace = ",".join(parts)
    if not trace:
        raise SolverError(f"--solver {solver!r}: expected replay:TRACE[,speed=X][,seed=S]")
    try:
        speed = float(options.get("speed", "1"))
    except ValueError:
        speed = -1.0
    if not (math.isfinite(speed) and speed > 0):
        raise SolverError(f"--solver {solver!r}: speed must be a number > 0")
    try:
        seed = int(options.get("seed", "0"))
    except ValueError:
        seed = -1
    if seed < 0:
        raise SolverError(f"--solver {solver!r}: seed must be an integer >= 0")
    return ReplaySpec(trace=trace, speed=speed, seed=seed)


def load(trace: str) -> Trace:
    """The trace file ``trace``, read once per process (per file modification time);
    ``SolverError`` (one line) when it is missing, not a trace file or records nothing."""
    path = Path(trace)
    if not path.is_file():
        raise SolverError(f"replay trace {trace!r}: no such file")
    key = (str(path.resolve()), path.stat().st_mtime)
    with _lock:
        if key not in _traces:
            _traces[key] = _read(path)
        return _traces[key]


def _read(path: Path) -> Trace:
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise SolverError(f"replay trace {str(path)!r}: cannot read ({exc.strerror})") from None
    try:
        trace = Trace.decode(data)
    except DecodeError as exc:
        hint = "; write one with `locoman trace [RUN] OUT.trace --db DB`"
        raise SolverError(f"replay trace {str(path)!r}: not a trace file ({exc}){hint}") from None
    if not trace.kin:
        raise SolverError(f"replay trace {str(path)!r}: records no expanded node")
    return trace


def draw(items: list, seed: int, kind: str, prefix: str):
    """The item of ``items`` chosen by the SHA-256 of ``"<seed>:<kind>:<prefix>"``."""
    h = int(hashlib.sha256(f"{seed}:{kind}:{prefix}".encode()).hexdigest()[:16], 16)
    return items[h % len(items)]


def depth_of(prefix: str) -> int:
    """The depth of a prefix text: its number of modes minus one."""
    return len(prefix.split(";")) - 1


def answer_kin(trace: Trace, prefix: str, seed: int) -> KinematicResult:
    """The recorded (or drawn) kinematic result of ``prefix``."""
    if prefix in trace.kin:
        return trace.kin[prefix]
    pool = trace.prefixes("kin", depth_of(prefix))
    if not pool:
        return KinematicResult(
            feasible=False,
            j_kin=INFEASIBLE_COST,
            configurations=(),
            status="replay",
            reason=f"replay: no recorded kin answer at depth {depth_of(prefix)}",
            solver=SOLVER,
        )
    return trace.kin[draw(pool, seed, "kin", prefix)]


def answer_to(trace: Trace, prefix: str, seed: int, retry: bool) -> TrajectoryResult:
    """The recorded (or drawn) trajectory result of ``prefix``, the job's modes in it."""
    records = trace.to.get(prefix)
    if records is None:
        pool = trace.prefixes("to", depth_of(prefix))
        if not pool:
            return TrajectoryResult(
                validated=False,
                valid=False,
                j_res=1.0,
                j_jerk=0.0,
                durations=[],
                trajectory=None,
                status="replay",
                failures=[f"replay: no recorded TO answer at depth {depth_of(prefix)}"],
                j_to=INFEASIBLE_COST,
                solver=SOLVER,
            )
        records = trace.to[draw(pool, seed, "to", prefix)]
    record: ToRecord = next((r for r in records if r.retry == retry), records[0])
    r = record.result
    modes = tuple(prefix.split(";"))
    if r.trajectory is not None and r.trajectory.modes != modes:
        r = dataclasses.replace(r, trajectory=dataclasses.replace(r.trajectory, modes=modes))
    return r


def resolve(solver: str):
    """The handler of a ``replay:`` spec (reads the trace now: a bad file fails here)."""
    from locoman.workers.fakes import instant_sim

    spec = parse(solver)
    trace = load(spec.trace)

    def replay(job: Job, worker: str) -> Result:
        if job.kind == "sim":
            return instant_sim(job, worker)
        if job.kind == "kin":
            body = answer_kin(trace, job.prefix, spec.seed)
            time.sleep(body.solve_time_s / spec.speed)
            return KinResult(job_id=job.job_id, attempt=job.attempt, worker=worker, result=body)
        body = answer_to(trace, job.prefix, spec.seed, job.guess is not None)
        time.sleep(body.solve_time_s / spec.speed)
        return ToResult(job_id=job.job_id, attempt=job.attempt, worker=worker, result=body)

    return replay
