"""The shared result cache: solver results that every later run of the database reuses.

A row of ``result_cache`` is one solve already paid for, under the key

    (kind, scenario digest, settings digest, prefix text)

- ``kind``: ``kin`` (problem 8) or ``to`` (problem 10).
- scenario digest (``solve_digest``): SHA-256 of a canonical JSON of what a solve depends
  on, taken from the parsed ``Scenario`` (so TOML comments, whitespace, key order or
  ``1`` vs ``1.0`` change nothing): the robot, the box, the floor's friction, the table,
  the interfaces in order (body, frame, face, patch, friction, active), the allowed
  contacts, c_init and the goal. Not the name, the description, the file text nor
  ``[search]``: depth, β, iterations, seed, expansion rule, successor order and Γ's
  ``max_changes`` decide *which* prefixes are solved, never the outcome of a solve, so
  another seed, a larger budget or a resumed run hits.
- settings digest (``settings_digest``): ``[solver.kinematic]`` for a kin result; for a
  TO result ``[solver.kinematic]`` and ``[solver.trajopt]`` (a TO job starts from the
  node's kinematic configurations). Both include ``CACHE_VERSION`` and the wire version
  (``common.messages.VERSION``), so a new result layout starts an empty cache.
- the prefix text c_0;…;c_d (``Prefix.format``, as in ``jobs.prefix``); for a TO retry
  seeded with a sibling's solution (``coordinator.search.retry``) followed by `` <= `` and that
  sibling's prefix: the guess is one more input of the solve, itself a cached function
  of its own key.

(prefix, settings) is a sound key: a kin job of s_d is solved from its parent's
configurations (the warm start), which are the kin result of s_{d-1}, solved from its
own parent's, and so on down to c_init; every input of the solve is thus a
deterministic function of the prefix, the scenario and the settings. A TO job starts
from the node's own configurations: the same argument. (Up to the solvers' own
run-to-run determinism: the cache keeps the first answer paid for.)

Reads: the dispatcher asks ``RunCache.lookup`` just before it would lease a queued job
(``coordinator.queue.gate.replay``); on a hit the job is ``done`` (``jobs.cached``,
``solve_time_s`` 0: no solver time was spent by this run) and the cached result is
applied by ``gate.apply`` exactly as a worker's would be (the same node,
backpropagation and ``solutions`` rows); the job is never published, and the entry's
``hits`` goes up (``count_hit``). A TO result's embedded trajectory gets this run's
scenario text. An entry that does not decode is a miss: one warning line, the entry
deleted, the job solved again. Writes: ``gate.apply`` calls ``RunCache.remember`` for
every accepted worker result (never for a failed job or a lost worker), first writer
wins. Results of the test solvers (``UNCACHED_SOLVERS``) are never written, so a
``--solver instant`` run cannot feed pseudo-results to a real one. A run with
``runs.use_cache`` false (``--no-cache``) neither reads nor writes.

Sim jobs (MuJoCo rollouts, ``coordinator.owners.run``) are neither read nor written: a
rollout is cheap next to a solve, and a key would have to cover the plan's arrays and
the engine's version. A replayed TO result that validates queues its sim job as a
worker's would (``RunRecorder.to_done``).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import math
import time
from dataclasses import dataclass
from typing import Any

from sqlalchemy import Connection, bindparam, delete, select, update

from locoman.common.clitools import one_line
from locoman.common.errors import DecodeError
from locoman.common.messages import VERSION as WIRE_VERSION
from locoman.common.modes import initial_mode
from locoman.common.results import FAKE_SOLVERS, KinematicResult, TrajectoryResult
from locoman.common.scenario import Scenario
from locoman.common.statuses import JobKind
from locoman.coordinator.search.results import unusable
from locoman.coordinator.search.retry import GUESS_MARK
from locoman.coordinator.store import codec
from locoman.coordinator.store.conflict import insert_ignore
from locoman.coordinator.store.job_rows import JobRow
from locoman.coordinator.store.prepared import Prepared
from locoman.coordinator.store.retries import solution_prefix
from locoman.coordinator.store.schema import result_cache

log = logging.getLogger("locoman.cache")

CACHE_VERSION = 3
"""Part of every settings digest: bump it when a change of the solvers' code or of this
key makes the stored results wrong for the new code. 2: the kinematic
re-check's unlaunched-flight rule also holds for a box a palm touches while it sticks
to its support, and a refused prefix's reason lists every attempt. 3: a
foot that the goal mode puts down is exempt from collision at knot N − 1
(``common.end_state.settling``): such sequences, cached as failures before, now solve."""

UNCACHED_SOLVERS = frozenset(FAKE_SOLVERS)
"""``result.solver`` of the test solvers (``workers.fakes``): never written."""

RESULT_TYPES: dict[str, type] = {JobKind.KIN: KinematicResult, JobKind.TO: TrajectoryResult}
KEY_COLUMNS = ["kind", "scenario_digest", "settings_digest", "prefix"]
_LOOKUP = Prepared(
    select(result_cache.c.id, result_cache.c.result).where(
        *(result_cache.c[name] == bindparam(name) for name in KEY_COLUMNS)
    )
)
_COUNT_HIT = Prepared(
    update(result_cache)
    .where(result_cache.c.id == bindparam("entry"))
    .values(hits=result_cache.c.hits + 1)
)


def _plain(value: Any) -> Any:
    """Dataclasses, maps and sequences -> JSON values; every number as a float."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if value is None or isinstance(value, bool | str):
        return value
    if isinstance(value, int | float):
        return float(value)
    raise TypeError(f"cannot digest a {type(value).__name__}")


def _digest(value: Any) -> str:
    text = json.dumps(_plain(value), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def solve_digest(scenario: Scenario) -> str:
    """The key's scenario digest: what a solve depends on, without ``[search]``."""
    return _digest(
        {
            "robot": scenario.robot,
            "box": scenario.box,
            "floor_friction": scenario.floor_friction,
            "table": scenario.table,
            "interfaces": scenario.interfaces,
            "allowed": scenario.allowed,
            "initial_mode": initial_mode(scenario).format(),
            "goal": scenario.goal,
        }
    )


def settings_digest(scenario: Scenario, kind: str) -> str:
    """The key's settings digest of a ``kind`` result (see the module doc)."""
    settings: dict[str, Any] = {"cache": CACHE_VERSION, "wire": WIRE_VERSION}
    settings["kinematic"] = scenario.kinematic
    if kind == JobKind.TO:
        settings["trajopt"] = scenario.trajopt
    return _digest(settings)


@dataclass(frozen=True)
class CacheKey:
    kind: str
    scenario_digest: str
    settings_digest: str
    prefix: str

    def values(self) -> dict[str, str]:
        return dataclasses.asdict(self)


def cache_key(scenario: Scenario, kind: str, prefix: str) -> CacheKey:
    """The key of the ``kind`` result of ``prefix`` (its text form) in ``scenario``."""
    return CacheKey(kind, solve_digest(scenario), settings_digest(scenario, kind), prefix)


Result = KinematicResult | TrajectoryResult


def _unusable_stored(kind: str, result: Result) -> str | None:
    """What the gate asks of a worker's TO result (``search.results.unusable``), asked
    again of a stored one; a stored feasible kinematic result needs a finite J_kin."""
    if kind == JobKind.KIN:
        if result.feasible and not math.isfinite(result.j_kin):
            return "a feasible kinematic result without a finite J_kin"
        return None
    return unusable(kind, result)


@dataclass(frozen=True)
class CacheHit:
    """A stored result that answers a job: its ``result_cache`` row id and the result."""

    entry: int
    result: Result


class RunCache:
    """One run's side of the cache: on or off (``runs.use_cache``) and its digests."""

    def __init__(self, run: dict, scenario: Scenario) -> None:
        self.run_id: int = run["id"]
        self.enabled = bool(run.get("use_cache", True))
        self.scenario_text: str = run["scenario_text"]
        self.scenario_digest = solve_digest(scenario)
        self.settings = {kind: settings_digest(scenario, kind) for kind in RESULT_TYPES}

    def key(self, conn: Connection, job: JobRow) -> CacheKey:
        """The key of ``job``; a TO retry's prefix names its guess's too (``GUESS_MARK``)."""
        prefix = job.prefix
        if job.guess_id is not None:
            prefix = f"{prefix}{GUESS_MARK}{solution_prefix(conn, job.guess_id)}"
        return CacheKey(job.kind, self.scenario_digest, self.settings[job.kind], prefix)

    def lookup(self, conn: Connection, job: JobRow) -> CacheHit | None:
        """The entry and result of ``job``'s key, or None: off, a miss, or a bad entry
        (warned in one line and deleted, so the next real result replaces it); never
        a hit for a kind the cache does not hold (a sim job)."""
        if not self.enabled or job.kind not in RESULT_TYPES:
            return None
        key = self.key(conn, job)
        row = _LOOKUP.run(conn, **key.values()).first()
        if row is None:
            return None
        try:
            result = codec.decode_result(RESULT_TYPES[key.kind], row.result)
            problem = _unusable_stored(key.kind, result)
            if problem is not None:
                raise DecodeError(problem)
        except DecodeError as exc:
            log.warning(
                "result cache: entry %d (%s job %d of run %d) is unusable, solving it again: %s",
                row.id,
                key.kind,
                job.id,
                self.run_id,
                one_line(exc),
            )
            conn.execute(delete(result_cache).where(result_cache.c.id == row.id))
            return None
        if isinstance(result, TrajectoryResult) and result.trajectory is not None:
            result.trajectory = result.trajectory.replace(scenario=self.scenario_text)
        return CacheHit(row.id, result)

    def count_hit(self, conn: Connection, hit: CacheHit) -> None:
        """The entry answered a job of this run."""
        _COUNT_HIT.run(conn, entry=hit.entry)

    def remember(self, conn: Connection, job: JobRow, result: Result) -> bool:
        """Store a worker's accepted result of ``job``; False if off, a test solver's, or
        the key is already stored (the first result stays), or of a kind the cache does
        not hold."""
        if not self.enabled or job.kind not in RESULT_TYPES:
            return False
        if result.solver in UNCACHED_SOLVERS:
            return False
        values = dict(
            self.key(conn, job).values(),
            result=codec.encode_result(result),
            solver=result.solver,
            solve_time_s=result.solve_time_s,
            run_id=self.run_id,
            created_at=time.time(),
            hits=0,
        )
        return insert_ignore(conn, result_cache, values, KEY_COLUMNS)
