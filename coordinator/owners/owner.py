"""``JobOwner``: what the job queue asks of whoever queued a job.

A job belongs to a run's search (``coordinator.owners.run.RunRecorder``) or to a pruning
audit (``coordinator.owners.audit.AuditRecorder``, ``jobs.audit_id``). The
queue (``coordinator.queue``: scheduler, dispatch, gate) knows only this face: the
scenario a ``Job`` names, the warm start, guess and plan it carries, the owner's side of
the result cache, what a result or a failure for good writes, and when the owner is
finished. Both owners implement it structurally; a kind of job an owner never queues
(an audit's kin or sim job) raises ``TypeError``.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from sqlalchemy import Connection

from locoman.common.messages import Configurations
from locoman.common.results import KinematicResult, SimulationResult, TrajectoryResult
from locoman.common.trajectory import Trajectory
from locoman.coordinator.store.cache import RunCache
from locoman.coordinator.store.job_rows import JobRow


@runtime_checkable
class JobOwner(Protocol):
    """A run's search or a pruning audit, as the job queue sees it."""

    scenario_name: str
    scenario_text: str
    scenario_digest: str
    cache: RunCache

    @property
    def finished(self) -> bool:
        """No job of this owner is open, and it will queue none."""
        ...

    def close(self, conn: Connection) -> str | None:
        """Write how the owner ended; a line for the log, or None."""
        ...

    def choose(self, conn: Connection) -> JobRow | None:
        """A new job to lease now (a run's next expansion), or None."""
        ...

    def warm_start(self, job: JobRow) -> Configurations | None: ...

    def guess(self, conn: Connection, job: JobRow) -> Trajectory | None: ...

    def plan(self, conn: Connection, job: JobRow) -> Trajectory | None: ...

    def kin_done(self, conn: Connection, job: JobRow, result: KinematicResult) -> list[JobRow]: ...

    def kin_failed(self, conn: Connection, job: JobRow, reason: str) -> None: ...

    def to_done(self, conn: Connection, job: JobRow, result: TrajectoryResult) -> list[JobRow]: ...

    def to_failed(self, conn: Connection, job: JobRow, reason: str) -> None: ...

    def sim_done(self, conn: Connection, job: JobRow, result: SimulationResult) -> list[JobRow]: ...

    def sim_failed(self, conn: Connection, job: JobRow, reason: str) -> None: ...
