"""The tables of a search database (described column by column in docs/architecture.md).

``runs``, ``nodes``, ``jobs``, ``solutions`` hold the search and ``simulations`` the
MuJoCo rollouts of its validated solutions (a run with ``runs.simulate``); ``audits`` and
``audit_verdicts`` the pruning audits of finished runs (``coordinator.owners.audit``: the full
TO of pruned goal prefixes, their jobs marked by ``jobs.audit_id``); ``lease`` holds the one
coordinator that may write it (``coordinator.store.lease``) and ``workers`` what that
coordinator knows about its workers (``coordinator.queue.registry``); ``result_cache`` holds
the solver results every run of the database may reuse (``coordinator.store.cache``).

The columns holding a solver's result are named after the fields of its result type
(``common.results``): ``nodes`` carries every ``KinematicResult`` field (``status``
as ``kin_status``, the node's own ``status`` being the tree's), ``solutions`` every
``TrajectoryResult`` wire field and the behaviour ``family`` of its mode sequence
(``common.families``), ``simulations`` every ``SimulationResult`` field.
``SCHEMA_VERSION`` is stamped in SQLite's ``PRAGMA user_version``; ``coordinator.store.db``
refuses a file of another version.
"""

from __future__ import annotations

from dataclasses import dataclass

from sqlalchemy import (
    Boolean,
    Column,
    Float,
    ForeignKey,
    Index,
    Integer,
    LargeBinary,
    MetaData,
    String,
    Table,
    Text,
)

from locoman.common.errors import StoreError
from locoman.common.statuses import JobStatus, RunStatus

SCHEMA_VERSION = 6
"""1 (unstamped, ``user_version`` 0): the first layout; 2: result-named columns, ``validated``;
3: ``solutions.family`` (``common.families``), the shared ``result_cache`` with ``runs.use_cache``
and ``jobs.cached`` (``coordinator.store.cache``); 4: ``audits``, ``audit_verdicts`` and
``jobs.audit_id`` (``coordinator.owners.audit``); 5: ``jobs.guess_id`` (a TO retry
warm-started from a sibling's solution, ``coordinator.search.retry``); 6: ``runs.simulate``,
``solutions.executed``, ``jobs.solution_id`` and ``simulations`` (validated solutions rolled
out in MuJoCo). A writer
upgrades a version-3, 4 or 5 file in place (``UPGRADES``: new tables and columns that are
nullable or have a default, nothing rewritten)."""

UPGRADES = {
    3: ("ALTER TABLE jobs ADD COLUMN audit_id INTEGER REFERENCES audits (id)",),
    4: ("ALTER TABLE jobs ADD COLUMN guess_id INTEGER",),
    5: (
        "ALTER TABLE runs ADD COLUMN simulate BOOLEAN NOT NULL DEFAULT 0",
        "ALTER TABLE solutions ADD COLUMN executed BOOLEAN",
        "ALTER TABLE jobs ADD COLUMN solution_id INTEGER",
    ),
}
"""Version -> the SQL (besides ``create_all``'s new tables) that lifts it to version + 1."""

RUN_STATUSES = tuple(RunStatus)
KIN_COLUMN = {"status": "kin_status"}
"""``KinematicResult`` fields stored under another column name in ``nodes``."""

metadata = MetaData()

runs = Table(
    "runs",
    metadata,
    Column("id", Integer, primary_key=True),
    Column("scenario", String, nullable=False),
    Column("scenario_text", Text, nullable=False),
    Column("iterations", Integer, nullable=False),
    Column("depth", Integer, nullable=False),
    Column("beta", Float, nullable=False),
    Column("seed", Integer, nullable=False),
    Column("status", String, nullable=False, default=RunStatus.QUEUED),
    Column("reason", Text),
    Column("iterations_done", Integer, nullable=False, default=0),
    Column("expansions_failed", Integer, nullable=False, default=0),
    Column("rng_state", Text),
    Column("use_cache", Boolean, nullable=False, default=True),  # off: `--no-cache`
    # on: `--simulate`, every validated solution gets a sim job (a MuJoCo rollout)
    Column("simulate", Boolean, nullable=False, default=False),
    Column("created_at", Float, nullable=False),
    Column("started_at", Float),
    Column("finished_at", Float),
)

nodes = Table(
    "nodes",
    metadata,
    Column("id", Integer, primary_key=True),
    Column("run_id", Integer, ForeignKey("runs.id"), nullable=False),
    Column("parent_id", Integer, ForeignKey("nodes.id")),
    Column("depth", Integer, nullable=False),
    Column("mode", Text, nullable=False),
    Column("prefix", Text, nullable=False),
    Column("status", String, nullable=False),
    Column("terminal", Boolean, nullable=False, default=False),
    Column("goal", Boolean, nullable=False, default=False),
    Column("exhausted", Boolean, nullable=False, default=False),
    Column("visits", Integer, nullable=False, default=0),
    Column("cost_sum", Float, nullable=False, default=0.0),
    Column("j_kin", Float),
    Column("j_to", Float),
    Column("successor_order", Text, nullable=False, default="[]"),
    Column("next_successor", Integer, nullable=False, default=0),
    Column("kin_job_id", Integer),
    # the KinematicResult of the expansion (common.results), field by field
    Column("feasible", Boolean),
    Column("configurations", LargeBinary),
    Column("solve_time_s", Float),
    Column("iterations", Integer),
    Column("kin_status", String),
    Column("max_violation", Float),
    Column("reason", Text),
    Column("attempts", Integer),
    Column("warm", Boolean),
    Column("residuals", Text),
    Column("solver", String),
    Column("created_at", Float, nullable=False),
    Index("ix_nodes_run_prefix", "run_id", "prefix", unique=True),
    Index("ix_nodes_parent", "parent_id"),
)

jobs = Table(
    "jobs",
    metadata,
    Column("id", Integer, primary_key=True),
    Column("run_id", Integer, ForeignKey("runs.id"), nullable=False),
    Column("node_id", Integer, ForeignKey("nodes.id"), nullable=False),
    Column("kind", String, nullable=False),
    Column("prefix", Text, nullable=False),
    Column("status", String, nullable=False, default=JobStatus.QUEUED),
    Column("attempts", Integer, nullable=False, default=0),
    Column("worker", String),
    Column("lease_until", Float),
    Column("created_at", Float, nullable=False),
    Column("leased_at", Float),
    Column("finished_at", Float),
    Column("solve_time_s", Float),
    Column("child_id", Integer, ForeignKey("nodes.id")),
    Column("error", Text),
    Column("cached", Boolean, nullable=False, default=False),  # done from result_cache
    # a pruning audit's TO job (coordinator.owners.audit); NULL: the run's own search
    Column("audit_id", Integer, ForeignKey("audits.id")),
    # a TO retry: the id of the sibling solution whose trajectory is its warm start
    # (NULL: the node's own kinematic configurations; coordinator.search.retry). No foreign
    # key: solutions.job_id already points here, and the cycle would defeat create_all
    Column("guess_id", Integer),
    # a sim job: the solutions.id whose trajectory it rolls out (NULL for kin and TO jobs;
    # no foreign key, for the same reason as guess_id)
    Column("solution_id", Integer),
    Index("ix_jobs_status", "status", "run_id"),
)

solutions = Table(
    "solutions",
    metadata,
    Column("id", Integer, primary_key=True),
    Column("run_id", Integer, ForeignKey("runs.id"), nullable=False),
    Column("node_id", Integer, ForeignKey("nodes.id"), nullable=False),
    Column("job_id", Integer, ForeignKey("jobs.id"), nullable=False, unique=True),
    # the TrajectoryResult (common.results), field by field
    Column("validated", Boolean, nullable=False),
    Column("valid", Boolean, nullable=False),
    Column("j_res", Float),
    Column("j_jerk", Float),
    Column("j_to", Float),
    Column("durations", Text, nullable=False, default="[]"),
    Column("trajectory", LargeBinary),
    Column("solve_time_s", Float),
    Column("iterations", Integer),
    Column("status", String),
    Column("residuals", Text, nullable=False, default="{}"),
    Column("failures", Text, nullable=False, default="[]"),
    Column("timings", Text, nullable=False, default="{}"),
    Column("solver", String, nullable=False, default="ipopt"),
    # the behaviour family of the node's mode sequence (common.families); the recorder
    # labels every solution, validated or not; NULL only for a row written without it
    Column("family", String),
    # the MuJoCo rollout's verdict (simulations.executed); NULL: not simulated (yet)
    Column("executed", Boolean),
    Column("created_at", Float, nullable=False),
)

simulations = Table(
    "simulations",
    metadata,
    Column("id", Integer, primary_key=True),
    Column("run_id", Integer, ForeignKey("runs.id"), nullable=False),
    Column("solution_id", Integer, ForeignKey("solutions.id"), nullable=False),
    Column("job_id", Integer, ForeignKey("jobs.id"), nullable=False, unique=True),
    # the SimulationResult (common.results), field by field
    Column("executed", Boolean, nullable=False),
    Column("first_failure", String),  # NULL when executed
    Column("criteria", Text, nullable=False, default="{}"),  # JSON name -> held
    Column("figures", Text, nullable=False, default="{}"),  # JSON name -> value
    Column("wall_time_s", Float),
    Column("engine", String),
    Column("trajectory", LargeBinary),  # the simulated motion (msgpack of the arrays)
    Column("created_at", Float, nullable=False),
    Index("ix_simulations_solution", "solution_id"),
)

result_cache = Table(
    "result_cache",
    metadata,
    Column("id", Integer, primary_key=True),
    # the key (coordinator.store.cache): job kind, what the solve depends on, the prefix text
    Column("kind", String, nullable=False),
    Column("scenario_digest", String, nullable=False),
    Column("settings_digest", String, nullable=False),
    Column("prefix", Text, nullable=False),
    # the result's wire map (common.wire), msgpack (coordinator.store.codec.encode_result)
    Column("result", LargeBinary, nullable=False),
    Column("solver", String),
    Column("solve_time_s", Float),
    Column("run_id", Integer),  # the run whose worker paid for the solve
    Column("created_at", Float, nullable=False),
    Column("hits", Integer, nullable=False, default=0),
    Index(
        "ix_result_cache_key", "kind", "scenario_digest", "settings_digest", "prefix", unique=True
    ),
)

audits = Table(
    "audits",
    metadata,
    Column("id", Integer, primary_key=True),
    Column("run_id", Integer, ForeignKey("runs.id"), nullable=False),  # the audited run
    Column("seed", Integer, nullable=False),  # of the sample of candidates
    Column("requested", Integer, nullable=False),  # --false-negatives N
    Column("candidates", Integer, nullable=False),  # pruned goal prefixes of the run
    Column("status", String, nullable=False),  # running | done | stopped
    Column("reason", Text),
    Column("created_at", Float, nullable=False),
    Column("finished_at", Float),
)

audit_verdicts = Table(
    "audit_verdicts",
    metadata,
    Column("id", Integer, primary_key=True),
    Column("audit_id", Integer, ForeignKey("audits.id"), nullable=False),
    Column("node_id", Integer, ForeignKey("nodes.id"), nullable=False),  # the pruned node
    Column("job_id", Integer, ForeignKey("jobs.id"), nullable=False, unique=True),
    Column("prefix", Text, nullable=False),
    # NULL until answered: false_negative (the TO validates) | pruned_rightly | failed
    Column("verdict", String),
    # the TrajectoryResult's verdict fields (common.results)
    Column("validated", Boolean),
    Column("valid", Boolean),
    Column("j_to", Float),
    Column("j_res", Float),
    Column("status", String),
    Column("iterations", Integer),
    Column("solve_time_s", Float),
    Column("solver", String),
    Column("failures", Text),
    Column("reason", Text),  # a failed job's error
    Column("trajectory", LargeBinary),  # kept for a false negative only
    Column("finished_at", Float),
)

lease = Table(
    "lease",
    metadata,
    Column("id", Integer, primary_key=True),  # always 1: one coordinator per database
    Column("holder", String, nullable=False),
    Column("host", String, nullable=False),
    Column("pid", Integer, nullable=False),
    Column("purpose", String, nullable=False),
    Column("listen", String),
    Column("cluster", String),
    Column("stale_after_s", Float, nullable=False),
    Column("started_at", Float, nullable=False),
    Column("heartbeat_at", Float, nullable=False),
    Column("released_at", Float),
    Column("counters", Text, nullable=False, default="{}"),
)

workers = Table(
    "workers",
    metadata,
    Column("id", String, primary_key=True),
    Column("kind", String, nullable=False),
    Column("host", String),
    Column("pid", Integer),
    Column("status", String, nullable=False),  # live | gone
    Column("current_job", Integer),
    Column("jobs_done", Integer, nullable=False, default=0),
    Column("jobs_failed", Integer, nullable=False, default=0),
    Column("bad_messages", Integer, nullable=False, default=0),
    Column("joined_at", Float, nullable=False),
    Column("left_at", Float),
    Column("last_seen", Float, nullable=False),
)


@dataclass(frozen=True)
class ColumnInfo:
    """One column of the schema as ``locoman schema`` shows it: SQL type, NULL allowed,
    part of the primary key, the ``table.column`` it references (or None)."""

    table: str
    name: str
    type: str
    nullable: bool
    primary_key: bool
    references: str | None


def describe_schema(table: str | None = None) -> list[ColumnInfo]:
    """Every column of every table (or of ``table``), in declaration order; an unknown
    table raises ``StoreError`` naming the tables."""
    if table is not None and table not in metadata.tables:
        raise StoreError(f"no table {table!r}; valid: {', '.join(metadata.tables)}")
    chosen = [metadata.tables[table]] if table is not None else metadata.tables.values()
    return [
        ColumnInfo(
            t.name,
            c.name,
            str(c.type),
            bool(c.nullable),
            bool(c.primary_key),
            next((fk.target_fullname for fk in c.foreign_keys), None),
        )
        for t in chosen
        for c in t.columns
    ]
