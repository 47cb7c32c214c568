"""MCTS over contact-mode prefixes (paper Sec. III-C, eq. 11-17), mirrored in the store.

A node is a prefix s_d = (c_0..c_d) (eq. 11). The tree lives in memory for speed and
every change is written to the store in the caller's transaction, so a restarted
coordinator rebuilds the same tree from the database (``Search.load``).

- *Selection* (eq. 17): from the root, descend into the feasible, non-exhausted child
  minimising  V̄(v,a) − β·sqrt(log N(v) / (N(v,a)+1)); a node with untried successors is
  expanded instead. Virtual loss: every in-flight expansion below a node counts as one
  extra visit of cost ``VIRTUAL_LOSS`` in N and V̄, so W parallel selections spread.
- *Expansion* (eq. 12): the untried successors of c_d ∈ Γ(c_d) are tried in an order
  drawn once per node from the run's seeded ``numpy.random.Generator`` (PCG64; its state
  is stored in ``runs.rng_state`` after every draw). ``select`` writes a ``kin`` job.
- *Node value* (eq. 13-16): J = J_kin + J_TO. On a kin result the child is created
  (``feasible``/``infeasible``) and J_kin is backed up along the path (one visit each).
  An infeasible child backs up one visit with ``INFEASIBLE_COST`` = 1.0: J_kin is scaled
  to O(1), so 1.0 reads as "no progress". When a TO job returns, J_TO = J_res +
  w_jerk·J_jerk (eq. 15; ``INFEASIBLE_COST`` if it did not converge) is added to
  ``cost_sum`` along the path without counting a visit again.
- A node is *terminal* at the depth limit or at the goal mode (``is_goal_mode``; the
  region X_goal is then problem (8)'s attraction and problem (10)'s constraint, a box
  flying over X_goal is not placed); goal-reaching feasible children get a ``to`` job.
  A node whose successors are all tried and whose children are all resolved and
  exhausted is *exhausted*; an exhausted root ends the run early.
- One iteration = one completed expansion. Root visits = completed iterations.
"""

from __future__ import annotations

import json
import math

import numpy as np
from sqlalchemy import Connection

from common.messages import Configurations, decode_configurations, encode_configurations
from common.modes import Mode, initial_mode, is_goal_mode, successors
from common.scenario import Scenario
from common.scenario_files import parse_scenario
from coordinator import store
from coordinator.tree import Expansion, TreeNode

INFEASIBLE_COST = 1.0
VIRTUAL_LOSS = 1.0


class Search:
    """The MCTS of one run; every method takes the caller's open transaction ``conn``."""

    def __init__(self, run: dict, scenario: Scenario) -> None:
        self.run_id: int = run["id"]
        self.scenario = scenario
        self.scenario_name: str = run["scenario"]
        self.scenario_text: str = run["scenario_text"]
        self.budget: int = run["iterations"]
        self.depth_limit: int = run["depth"]
        self.beta: float = run["beta"]
        self.iterations: int = run["iterations_done"]
        self.failed: int = run["expansions_failed"]
        self.rng = np.random.Generator(np.random.PCG64(run["seed"]))
        if run["rng_state"]:
            self.rng.bit_generator.state = json.loads(run["rng_state"])
        self.w_jerk = scenario.trajopt.w_jerk if scenario.trajopt else 0.0
        self.nodes: dict[int, TreeNode] = {}
        self.root: TreeNode | None = None
        self.to_pending = 0
        self.new_jobs: list[int] = []  # TO jobs queued by record_kin, for the scheduler
        self._modes: dict[str, Mode] = {}
        self._succ: dict[Mode, tuple[Mode, ...]] = {}

    # ------------------------------------------------------------ construction
    @classmethod
    def load(cls, conn: Connection, run_id: int) -> Search:
        """Start a queued run (create the root) or rebuild a running one from the store."""
        run = store.get_run(conn, run_id)
        scenario = parse_scenario(run["scenario_text"], source=run["scenario"])
        search = cls(run, scenario)
        rows = store.run_nodes(conn, run_id)
        if not rows:
            search._create_root(conn)
        for row in rows:
            search._adopt(row)
        for job in store.active_jobs(conn, run_id):
            if job["kind"] == "kin":
                search._add_in_flight(search.nodes[job["node_id"]])
            else:
                search.to_pending += 1
        if run["status"] == "queued":
            store.update_run(conn, run_id, status="running", started_at=_now())
        return search

    def _create_root(self, conn: Connection) -> None:
        mode = initial_mode(self.scenario)
        row = dict(
            run_id=self.run_id,
            parent_id=None,
            depth=0,
            mode=mode.format(),
            prefix=mode.format(),
            status="root",
            terminal=False,
            goal=False,
            visits=0,
            cost_sum=0.0,
            successor_order=json.dumps(self._draw_order(mode)),
            next_successor=0,
        )
        row["id"] = store.insert_node(conn, **row)
        self._save_rng(conn)
        self._adopt(row)

    def _adopt(self, row: dict) -> TreeNode:
        parent = self.nodes.get(row["parent_id"]) if row["parent_id"] is not None else None
        blob = row.get("configurations")
        node = TreeNode(
            id=row["id"],
            parent=parent,
            depth=row["depth"],
            mode=self._mode(row["mode"]),
            prefix=row["prefix"],
            status=row["status"],
            terminal=bool(row["terminal"]),
            goal=bool(row["goal"]),
            visits=row["visits"],
            cost_sum=row["cost_sum"],
            j_kin=row.get("j_kin"),
            j_to=row.get("j_to"),
            order=json.loads(row["successor_order"]),
            next_successor=row["next_successor"],
            exhausted=bool(row.get("exhausted", False)),
            configurations=decode_configurations(blob) if blob else None,
        )
        self.nodes[node.id] = node
        if parent is None:
            self.root = node
        else:
            parent.children.append(node)
        return node

    def _mode(self, text: str) -> Mode:
        if text not in self._modes:
            self._modes[text] = Mode.parse(text, self.scenario)
        return self._modes[text]

    def _successors(self, mode: Mode) -> tuple[Mode, ...]:
        if mode not in self._succ:
            self._succ[mode] = successors(mode, self.scenario)
        return self._succ[mode]

    def _draw_order(self, mode: Mode) -> list[int]:
        return [int(i) for i in self.rng.permutation(len(self._successors(mode)))]

    def _save_rng(self, conn: Connection) -> None:
        store.update_run(conn, self.run_id, rng_state=json.dumps(self.rng.bit_generator.state))

    # ------------------------------------------------------------ state
    @property
    def in_flight(self) -> int:
        return self.root.in_flight if self.root else 0

    @property
    def budget_left(self) -> int:
        return self.budget - self.iterations - self.failed - self.in_flight

    @property
    def exhausted(self) -> bool:
        return self.root is not None and self.root.exhausted

    @property
    def finished(self) -> bool:
        """No expansion can or may start, and nothing (kin or TO) is still in flight."""
        idle = self.in_flight == 0 and self.to_pending == 0
        return idle and (self.exhausted or self.budget_left <= 0)

    def end_reason(self) -> tuple[str, str]:
        if self.exhausted and self.iterations + self.failed < self.budget:
            return "exhausted", (
                f"root exhausted after {self.iterations} iterations: every "
                f"prefix up to depth {self.depth_limit} expanded or pruned"
            )
        return "done", f"iteration budget of {self.budget} spent"

    # ------------------------------------------------------------ selection (eq. 17)
    def score(self, parent: TreeNode, child: TreeNode) -> float:
        """Eq. (17) with virtual loss: V̄(v,a) − β sqrt(log N(v) / (N(v,a)+1))."""
        n_parent = parent.visits + parent.in_flight
        n_child = child.visits + child.in_flight
        mean = (child.cost_sum + VIRTUAL_LOSS * child.in_flight) / max(n_child, 1)
        explore = math.sqrt(math.log(max(n_parent, 1)) / (n_child + 1))
        return mean - self.beta * explore

    def _descend(self, node: TreeNode) -> TreeNode | None:
        if node.exhausted:
            return None
        if node.untried:
            return node
        options = [c for c in node.children if c.status == "feasible" and not c.exhausted]
        options.sort(key=lambda c: (self.score(node, c), c.id))
        for child in options:
            found = self._descend(child)
            if found is not None:
                return found
        return None

    def select(self, conn: Connection) -> Expansion | None:
        """Pick the next expansion by eq. (17) and queue its kin job; None if none may start."""
        if self.budget_left <= 0 or self.root is None:
            return None
        node = self._descend(self.root)
        if node is None:
            return None
        mode = self._successors(node.mode)[node.order[node.next_successor]]
        node.next_successor += 1
        prefix = f"{node.prefix};{mode.format()}"
        store.update_node(conn, node.id, next_successor=node.next_successor)
        job_id = store.insert_job(conn, self.run_id, node.id, "kin", prefix)
        self._add_in_flight(node)
        return Expansion(job_id, node, prefix)

    def _add_in_flight(self, node: TreeNode) -> None:
        node.pending += 1
        for n in node.path():
            n.in_flight += 1

    def _drop_in_flight(self, node: TreeNode) -> None:
        node.pending -= 1
        for n in node.path():
            n.in_flight -= 1

    # ------------------------------------------------------------ results (eq. 13-16)
    def record_kin(
        self,
        conn: Connection,
        job: dict,
        feasible: bool,
        j_kin: float,
        configurations: Configurations | None,
        stats: dict,
    ) -> TreeNode:
        """Create the child of a completed expansion and back up J_kin (or the penalty)."""
        parent = self.nodes[job["node_id"]]
        self._drop_in_flight(parent)
        mode = self._mode(job["prefix"].rsplit(";", 1)[-1])
        depth = parent.depth + 1
        feasible = feasible and math.isfinite(j_kin)
        # the goal is the goal *mode* (box bottom on the tabletop); a box passing through
        # X_goal in flight (J_kin = 0) is not placed: its TO could never validate
        goal = feasible and is_goal_mode(mode, self.scenario)
        terminal = (not feasible) or goal or depth >= self.depth_limit
        order = [] if terminal else self._draw_order(mode)
        cost = j_kin if feasible else INFEASIBLE_COST
        row = dict(
            run_id=self.run_id,
            parent_id=parent.id,
            depth=depth,
            mode=mode.format(),
            prefix=job["prefix"],
            status="feasible" if feasible else "infeasible",
            terminal=terminal,
            goal=goal,
            exhausted=terminal or not order,
            visits=1,
            cost_sum=cost,
            j_kin=j_kin if math.isfinite(j_kin) else None,
            j_to=None,
            successor_order=json.dumps(order),
            next_successor=0,
            configurations=encode_configurations(configurations)
            if feasible and configurations
            else None,
            kin_job_id=job["id"],
            **stats,
        )
        row["id"] = store.insert_node(conn, **row)
        child = self._adopt({**row, "configurations": None})
        child.configurations = configurations if feasible else None
        store.backup(conn, [n.id for n in parent.path()], cost, 1)
        for n in parent.path():
            n.visits += 1
            n.cost_sum += cost
        self.iterations += 1
        store.update_run(conn, self.run_id, iterations_done=self.iterations)
        if order:
            self._save_rng(conn)
        store.set_job_child(conn, job["id"], child.id)
        if goal:
            self.new_jobs.append(store.insert_job(conn, self.run_id, child.id, "to", child.prefix))
            self.to_pending += 1
        self._update_exhausted(conn, parent)
        return child

    def record_kin_failed(self, conn: Connection, job: dict, error: str) -> TreeNode:
        """A kin job failed for good: a ``failed`` child (no visit, no backup), budget spent."""
        parent = self.nodes[job["node_id"]]
        self._drop_in_flight(parent)
        mode = self._mode(job["prefix"].rsplit(";", 1)[-1])
        row = dict(
            run_id=self.run_id,
            parent_id=parent.id,
            depth=parent.depth + 1,
            mode=mode.format(),
            prefix=job["prefix"],
            status="failed",
            terminal=True,
            goal=False,
            exhausted=True,
            visits=0,
            cost_sum=0.0,
            j_kin=None,
            j_to=None,
            successor_order="[]",
            next_successor=0,
            configurations=None,
            kin_job_id=job["id"],
            reason=error,
        )
        row["id"] = store.insert_node(conn, **row)
        child = self._adopt(row)
        self.failed += 1
        store.update_run(conn, self.run_id, expansions_failed=self.failed)
        store.set_job_child(conn, job["id"], child.id)
        self._update_exhausted(conn, parent)
        return child

    def record_to(
        self, conn: Connection, job: dict, converged: bool, j_res: float, j_jerk: float
    ) -> float:
        """Back up the J_TO correction of eq. (15) along the path (visits unchanged)."""
        node = self.nodes[job["node_id"]]
        ok = converged and math.isfinite(j_res) and math.isfinite(j_jerk)
        j_to = j_res + self.w_jerk * j_jerk if ok else INFEASIBLE_COST
        self._add_j_to(conn, node, j_to)
        return j_to

    def record_to_failed(self, conn: Connection, job: dict, error: str) -> None:
        """A TO job failed for good: J_TO = the penalty, reason kept on the node."""
        node = self.nodes[job["node_id"]]
        self._add_j_to(conn, node, INFEASIBLE_COST)
        store.update_node(conn, node.id, reason=f"trajectory job failed: {error}")

    def _add_j_to(self, conn: Connection, node: TreeNode, j_to: float) -> None:
        self.to_pending -= 1
        node.j_to = j_to
        store.update_node(conn, node.id, j_to=j_to)
        store.backup(conn, [n.id for n in node.path()], j_to, 0)
        for n in node.path():
            n.cost_sum += j_to

    def _update_exhausted(self, conn: Connection, node: TreeNode | None) -> None:
        while node is not None and not node.exhausted:
            done = (
                not node.untried
                and node.pending == 0
                and all(c.exhausted or c.status != "feasible" for c in node.children)
            )
            if not done:
                return
            node.exhausted = True
            store.update_node(conn, node.id, exhausted=True)
            node = node.parent

    # ------------------------------------------------------------ job payloads
    def warm_start(self, job: dict) -> Configurations | None:
        """Kin: the parent's configurations; TO: the node's own kinematic configurations."""
        return self.nodes[job["node_id"]].configurations


def _now() -> float:
    import time

    return time.time()
