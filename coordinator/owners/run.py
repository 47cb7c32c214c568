"""A run's search as the owner of its jobs: the tree's decisions <-> rows, in the
caller's transaction.

``RunRecorder`` pairs one run's ``Search`` (``coordinator.search.mcts``, pure) with the
store: ``load`` rebuilds the tree from the rows (or starts it), ``choose`` writes the
chosen expansion's kin job, and ``kin_done``/``kin_failed``/``to_done``/``to_failed``
apply a result to the tree and have the store write what it decided. The end of a kin
job is one ``store.write_child`` (the node row, a ``KinematicResult`` field by field in
``store.columns``; the backpropagation along the path; the run's counters and
generator state; the exhausted nodes; the TO job of a goal-reaching child). A TO result
writes the ``solutions`` row (a ``TrajectoryResult`` field by field, and the ``family``
of the node's mode sequence: every solution is labelled, validated or not, from its
modes and, when it has one, its trajectory) and may queue the retries of
``coordinator.search.retry``. Jobs are ``JobRow``s as the store returns them. ``cache``
is the run's side of the shared result cache (``coordinator.store.cache``): a cached
result is applied by the same ``kin_done``/``to_done``. A ``RunRecorder`` is a
``JobOwner`` (``coordinator.owners.owner``), the face the job queue sees.

A run with ``runs.simulate`` (``--simulate``) also queues a ``sim`` job for every
validated solution that has a trajectory, from a worker's result or a cache replay alike
(``jobs.solution_id`` names the solution); ``plan`` reads that trajectory for the job,
``sim_done`` writes the ``simulations`` row (a ``SimulationResult`` field by field) and
``solutions.executed``, ``sim_failed`` only counts the job out. Neither touches the tree:
a rollout judges a solution, it is no cost of eq. (13). The run is ``finished`` once its
tree is and no sim job is open.
"""

from __future__ import annotations

import json
import logging
import time

import numpy as np
from sqlalchemy import Connection

from locoman.common.clitools import one_line
from locoman.common.errors import DecodeError, ModeError, TrajectoryError
from locoman.common.families import family
from locoman.common.messages import Configurations
from locoman.common.modes import Mode, Prefix
from locoman.common.results import KinematicResult, SimulationResult, TrajectoryResult
from locoman.common.scenario import Scenario
from locoman.common.scenario_files import parse_scenario, scenario_digest
from locoman.common.statuses import JobKind, NodeStatus, RunStatus
from locoman.common.trajectory import Trajectory
from locoman.coordinator import store
from locoman.coordinator.search.mcts import Search
from locoman.coordinator.search.tree import Expand, Recorded, TreeNode, node_columns
from locoman.coordinator.store import codec, retries
from locoman.coordinator.store.cache import RunCache
from locoman.coordinator.store.columns import simulation_columns, solution_columns
from locoman.coordinator.store.job_rows import JobRow

log = logging.getLogger("locoman.recorder")


class RunRecorder:
    """One run: its ``Search`` and the rows that mirror it."""

    def __init__(self, run: dict, scenario: Scenario) -> None:
        self.run_id: int = run["id"]
        self.scenario = scenario
        self.scenario_name: str = run["scenario"]
        self.scenario_text: str = run["scenario_text"]
        self.scenario_digest = scenario_digest(self.scenario_text)
        self.cache = RunCache(run, scenario)
        self.simulate = bool(run.get("simulate", False))
        self.sim_pending = 0  # sim jobs queued or leased (they keep the run open)
        self.search = Search(
            scenario,
            budget=run["iterations"],
            depth_limit=run["depth"],
            beta=run["beta"],
            seed=run["seed"],
            rng_state=run["rng_state"],
            iterations=run["iterations_done"],
            failed=run["expansions_failed"],
        )
        self._modes: dict[str, Mode] = {}

    # ------------------------------------------------------------ loading
    @classmethod
    def load(cls, conn: Connection, run_id: int) -> RunRecorder:
        """Start a queued run (write its root) or rebuild a running one from its rows."""
        run = store.get_run(conn, run_id)
        rec = cls(run, parse_scenario(run["scenario_text"], source=run["scenario"]))
        rows = store.run_nodes(conn, run_id)
        if not rows:
            root = rec.search.start()
            rec._insert_root(conn, root)
            rec._save_rng(conn)
        for row in rows:
            rec.search.attach(rec._from_row(row))
        for job in store.active_jobs(conn, run_id):
            if job.kind == JobKind.KIN:
                rec.search.resume_expansion(rec.search.nodes[job.node_id])
            elif job.kind == JobKind.SIM:
                rec.sim_pending += 1
            else:
                rec.search.to_pending += 1
        if run["status"] == RunStatus.QUEUED:
            store.update_run(conn, run_id, status=RunStatus.RUNNING, started_at=time.time())
        return rec

    def _from_row(self, row: dict) -> TreeNode:
        parent = self.search.nodes.get(row["parent_id"]) if row["parent_id"] is not None else None
        modes = parent.prefix.modes if parent is not None else ()
        blob = row["configurations"]
        return TreeNode(
            id=row["id"],
            seq=-1,
            parent=parent,
            prefix=Prefix((*modes, self._mode(row["mode"]))),
            status=NodeStatus(row["status"]),
            terminal=bool(row["terminal"]),
            goal=bool(row["goal"]),
            visits=row["visits"],
            cost_sum=row["cost_sum"],
            j_kin=row["j_kin"],
            j_to=row["j_to"],
            order=json.loads(row["successor_order"]),
            next_successor=row["next_successor"],
            exhausted=bool(row["exhausted"]),
            configurations=codec.decode_configurations(blob) if blob else None,
            reason=row["reason"],
        )

    def _mode(self, text: str) -> Mode:
        if text not in self._modes:
            self._modes[text] = Mode.parse(text, self.scenario)
        return self._modes[text]

    # ------------------------------------------------------------ state the scheduler reads
    @property
    def iterations(self) -> int:
        return self.search.iterations

    @property
    def changes(self) -> int:
        """How many results the tree has recorded (``choose`` answers the same in between)."""
        return self.search.changes

    @property
    def finished(self) -> bool:
        """The tree is finished and no sim job is still queued or leased."""
        return self.search.finished and self.sim_pending == 0

    def end_reason(self) -> tuple[str, str]:
        return self.search.end_reason()

    def close(self, conn: Connection) -> str:
        """The run ended: its status and reason written; the line to log."""
        status, reason = self.end_reason()
        store.update_run(conn, self.run_id, status=status, reason=reason, finished_at=time.time())
        return f"run {self.run_id} {status}: {reason}"

    def warm_start(self, job: JobRow) -> Configurations | None:
        """Kin: the parent's configurations; TO: the node's own kinematic configurations."""
        return self.search.nodes[job.node_id].configurations

    def guess(self, conn: Connection, job: JobRow) -> Trajectory | None:
        """A TO retry's guess: its sibling solution's trajectory (``coordinator.search.retry``)."""
        solution = job.guess_id
        return None if solution is None else retries.guess_trajectory(conn, solution)

    def plan(self, conn: Connection, job: JobRow) -> Trajectory | None:
        """A sim job's plan: its solution's trajectory, with the run's scenario text (the
        rollout builds its scene from it); None if the row holds none that decodes (one
        warning line)."""
        blob = store.get_solution(conn, job.solution_id)["trajectory"]
        if blob is None:
            return None
        try:
            arrays = codec.decode_arrays(blob)
            arrays["scenario"] = np.array(self.scenario_text)
            return Trajectory.from_arrays(arrays)
        except (DecodeError, TrajectoryError) as exc:
            log.warning(
                "sim job %d: solution %d's trajectory is unusable: %s",
                job.id,
                job.solution_id,
                one_line(exc),
            )
            return None

    # ------------------------------------------------------------ decisions -> rows
    def choose(self, conn: Connection) -> JobRow | None:
        """The next expansion (eq. 17) as a queued kin job row; None if none may start."""
        expand: Expand | None = self.search.choose()
        if expand is None:
            return None
        parent = expand.parent
        store.update_node(conn, parent.id, next_successor=parent.next_successor)
        return store.insert_job(conn, self.run_id, parent.id, JobKind.KIN, expand.prefix.format())

    def kin_done(self, conn: Connection, job: JobRow, result: KinematicResult) -> list[JobRow]:
        """A kin result: the child row and everything it changed (one ``write_child``);
        new (TO) job rows."""
        parent = self.search.nodes[job.node_id]
        rec = self.search.record_kin(parent, self._child_prefix(job), result)
        run = {"iterations_done": self.search.iterations}
        node_id, new = store.write_child(conn, self.run_id, job, rec, run, result)
        self.search.index(rec.node, node_id)
        return new

    def kin_failed(self, conn: Connection, job: JobRow, reason: str) -> None:
        """A kin job failed for good: a ``failed`` child, the budget spent."""
        parent = self.search.nodes[job.node_id]
        rec = self.search.record_kin_failed(parent, self._child_prefix(job), reason)
        run = {"expansions_failed": self.search.failed}
        node_id, _ = store.write_child(conn, self.run_id, job, rec, run)
        self.search.index(rec.node, node_id)

    def to_done(self, conn: Connection, job: JobRow, result: TrajectoryResult) -> list[JobRow]:
        """A TO result: J_TO backpropagated (a retry's replaces the node's), the
        ``solutions`` row written (with its family); the retry jobs it queued."""
        node = self.search.nodes[job.node_id]
        if job.guess_id is None:
            rec = self.search.record_to(node, result.j_to)
        else:
            rec = self.search.record_retry(node, result.j_to)
        store.update_node(conn, rec.node.id, j_to=rec.node.j_to)
        self._write(conn, rec)
        written = store.insert_solution(
            conn,
            run_id=self.run_id,
            node_id=rec.node.id,
            job_id=job.id,
            family=family(rec.node.prefix, self.scenario, result.trajectory),
            **solution_columns(result),
        )
        new = self._retries(conn, node, job, result.validated)
        if written and self.simulate and result.validated and result.trajectory is not None:
            new.append(self._queue_sim(conn, node.id, job))
        return new

    def to_failed(self, conn: Connection, job: JobRow, reason: str) -> None:
        """A TO job failed for good: the penalty backpropagated, the reason on the node
        (a retry's failure keeps the first solve's cost and reason)."""
        node = self.search.nodes[job.node_id]
        if job.guess_id is not None:
            self.search.record_retry(node, node.j_to if node.j_to is not None else 0.0)
            return
        rec = self.search.record_to_failed(node, reason)
        store.update_node(conn, rec.node.id, j_to=rec.node.j_to, reason=rec.node.reason)
        self._write(conn, rec)

    def sim_done(self, conn: Connection, job: JobRow, result: SimulationResult) -> list[JobRow]:
        """A rollout's verdict: the ``simulations`` row and ``solutions.executed``; the
        tree is not touched. No new jobs."""
        self.sim_pending -= 1
        store.insert_simulation(
            conn,
            job.solution_id,
            result.executed,
            run_id=self.run_id,
            job_id=job.id,
            **simulation_columns(result),
        )
        return []

    def sim_failed(self, conn: Connection, job: JobRow, reason: str) -> None:
        """A sim job failed for good: its row says so (``jobs.error``); the solution stays
        not simulated (``solutions.executed`` NULL) and the tree is not touched."""
        self.sim_pending -= 1

    def _queue_sim(self, conn: Connection, node_id: int, job: JobRow) -> JobRow:
        """The sim job of the solution that TO job ``job`` just wrote."""
        solution = retries.solution_of_job(conn, job.id)
        self.sim_pending += 1
        return store.insert_job(
            conn, self.run_id, node_id, JobKind.SIM, job.prefix, solution_id=solution
        )

    def _retries(
        self, conn: Connection, node: TreeNode, job: JobRow, validated: bool
    ) -> list[JobRow]:
        """The retries a TO result earns its siblings or its node (``coordinator.search.retry``)."""
        if node.parent is None:
            return []
        parent_id = node.parent.id
        if validated:
            seed = retries.solution_of_job(conn, job.id)
            waiting = retries.waiting_siblings(conn, self.run_id, parent_id, node.id)
            return [self._queue_retry(conn, n, prefix, seed) for n, prefix in waiting]
        if job.guess_id is not None or retries.retried(conn, node.id):
            return []
        seed = retries.best_sibling(conn, self.run_id, parent_id, node.id)
        return [] if seed is None else [self._queue_retry(conn, node.id, job.prefix, seed)]

    def _queue_retry(self, conn: Connection, node_id: int, prefix: str, seed: int) -> JobRow:
        self.search.queue_retry()
        return store.insert_job(conn, self.run_id, node_id, JobKind.TO, prefix, guess_id=seed)

    # ------------------------------------------------------------ helpers
    def _child_prefix(self, job: JobRow) -> Prefix:
        """The prefix a kin job solved, read from its row (each mode parsed once per run;
        a text that does not parse raises ``Prefix.parse``'s error)."""
        try:
            return Prefix(tuple(self._mode(part) for part in job.prefix.split(";") if part.strip()))
        except ModeError:
            return Prefix.parse(job.prefix, self.scenario, check_chain=False)

    def _write(self, conn: Connection, rec: Recorded) -> None:
        store.backpropagate(conn, [(n.id, n.visits, n.cost_sum) for n in rec.path])

    def _save_rng(self, conn: Connection) -> None:
        store.update_run(conn, self.run_id, rng_state=self.search.rng_state())

    def _insert_root(self, conn: Connection, root: TreeNode) -> None:
        node_id = store.insert_node(conn, run_id=self.run_id, kin_job_id=None, **node_columns(root))
        self.search.index(root, node_id)
