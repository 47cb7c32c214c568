"""The statuses of runs, tree nodes, jobs and workers, and the job kinds.

One ``StrEnum`` each, shared by the store (column values), the tree and the CLI; being
``str`` subclasses they compare equal to, and are written to the database as, their
text.
"""

from __future__ import annotations

from enum import StrEnum


class RunStatus(StrEnum):
    QUEUED = "queued"
    RUNNING = "running"
    DONE = "done"
    EXHAUSTED = "exhausted"
    FAILED = "failed"


class NodeStatus(StrEnum):
    ROOT = "root"
    FEASIBLE = "feasible"
    INFEASIBLE = "infeasible"
    FAILED = "failed"  # the kin job failed for good: no answer, no visit


class JobStatus(StrEnum):
    QUEUED = "queued"
    LEASED = "leased"
    DONE = "done"
    FAILED = "failed"


class JobKind(StrEnum):
    KIN = "kin"  # problem (8) for a prefix
    TO = "to"  # problem (10) for a goal-reaching prefix
    SIM = "sim"  # a validated solution rolled out in MuJoCo (never touches the tree)


class WorkerStatus(StrEnum):
    LIVE = "live"
    GONE = "gone"
    UNKNOWN = "unknown"  # shown when no coordinator watches the token any more


ACTIVE_JOB = (JobStatus.QUEUED, JobStatus.LEASED)
