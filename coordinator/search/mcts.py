"""MCTS over contact-mode prefixes (paper Sec. III-C, eq. 11-17): pure tree logic.

A node is a prefix s_d = (c_0..c_d) (eq. 11). ``Search`` holds the tree in memory and
knows nothing of storage: it takes ``Prefix``/``Mode`` objects and results
(``common.results``) and answers with decisions (``coordinator.search.tree``: ``Expand``,
``Recorded``); ``coordinator.owners.run`` writes them, and rebuilds a ``Search`` from
the rows, so a restarted coordinator continues the same tree.

- *Selection* (eq. 17): from the root, descend into the feasible, non-exhausted child
  minimising  V̄(v,a) − β·sqrt(log N(v) / (N(v,a)+1)); a node with untried successors is
  expanded instead (``expansion = "full"``, the paper's rule) or, with progressive
  widening (``expansion = "widening"``, ``coordinator.search.widening``), only while it holds
  fewer than ⌈k·N(v)^α⌉ children, or when no child can be descended into. Virtual
  loss: every in-flight expansion below a node counts as one extra visit of cost
  ``VIRTUAL_LOSS`` in N and V̄, so W parallel selections spread. At most
  ``in_flight_cap`` expansions are in flight at once (``[search] max_in_flight``, by
  default ``common.scenario.auto_in_flight``: an eighth of the budget): beyond it,
  selections would be made on statistics most of the budget has not yet updated, and
  the search turns shallow (many workers on a small budget).
- *Expansion* (eq. 12): the untried successors of c_d ∈ Γ(c_d) are tried in an order
  drawn once per node from the run's seeded ``numpy.random.Generator`` (PCG64; its
  state is saved after every draw, ``Recorded.drew``), by ``[search] order``
  (``coordinator.search.ordering``: the paper's random permutation, or the object prior); one
  step above the depth limit, with ``goal_only_at_limit = true``, only the goal modes.
  ``choose`` returns ``Expand``.
- *Node value* (eq. 13-16): J = J_kin + J_TO. On a kin result the child is created
  (``feasible``/``infeasible``) and J_kin is backpropagated along the path (one visit
  each). An infeasible child backpropagates one visit of ``INFEASIBLE_COST`` = 1.0:
  J_kin is scaled to O(1), so 1.0 reads as "no progress". A TO result's J_TO (eq. 15,
  computed by the worker) is added to ``cost_sum`` along the path, no visit counted.
- A node is *terminal* at the depth limit or at the goal mode (``is_goal_mode``; the
  region X_goal is then problem (8)'s attraction and problem (10)'s constraint, a box
  flying over X_goal is not placed; where the box may slide on the goal surface, only
  once problem (8) put it in X_goal: ``reaches_goal``); goal-reaching feasible children get a TO job
  (``Recorded.queue_to``). A node whose successors are all tried and whose children
  are all resolved and exhausted is *exhausted*; an exhausted root ends the run early.
- One iteration = one completed expansion. Root visits = completed iterations.
"""

from __future__ import annotations

import json
import math

import numpy as np

from locoman.common.modes import Mode, Prefix, initial_mode, reaches_goal, successors
from locoman.common.results import INFEASIBLE_COST, KinematicResult
from locoman.common.scenario import Scenario, auto_in_flight
from locoman.common.statuses import NodeStatus, RunStatus
from locoman.coordinator.search.ordering import draw_order
from locoman.coordinator.search.tree import Expand, Recorded, TreeNode, node_columns
from locoman.coordinator.search.widening import Widening

VIRTUAL_LOSS = 1.0


class Search:
    """The MCTS of one run, in memory: decisions out, results in."""

    def __init__(
        self,
        scenario: Scenario,
        budget: int,
        depth_limit: int,
        beta: float,
        seed: int,
        rng_state: str | None = None,
        iterations: int = 0,
        failed: int = 0,
        widening: Widening | None = None,
        max_in_flight: int | None = None,
    ) -> None:
        self.scenario = scenario
        self.budget, self.depth_limit, self.beta = budget, depth_limit, beta
        if max_in_flight is None:  # the scenario's [search] max_in_flight
            max_in_flight = scenario.search.max_in_flight if scenario.search else 0
        self.in_flight_cap = max_in_flight or auto_in_flight(budget)
        # progressive widening, or None: "full" expansion (default: the scenario's [search])
        self.widening = widening if widening is not None else Widening.of(scenario.search)
        self.iterations, self.failed = iterations, failed
        self.rng = np.random.Generator(np.random.PCG64(seed))
        if rng_state:
            self.rng.bit_generator.state = json.loads(rng_state)
        self.nodes: dict[int, TreeNode] = {}  # by store id, once written
        self.root: TreeNode | None = None
        self.to_pending = 0
        #: counts the results recorded: ``choose`` cannot change its answer in between
        self.changes = 0
        self._seq = 0
        self._succ: dict[Mode, tuple[Mode, ...]] = {}

    # ------------------------------------------------------------ construction
    def start(self) -> TreeNode:
        """The root c_init (a new run); its successor order is the first draw."""
        prefix = Prefix((initial_mode(self.scenario),))
        root = self._node(None, prefix, NodeStatus.ROOT, terminal=False, goal=False)
        root.order = self._draw_order(prefix)
        return self.attach(root)

    def attach(self, node: TreeNode) -> TreeNode:
        """Add an existing node (its parent already attached) in creation order."""
        node.seq = self._seq
        self._seq += 1
        if node.parent is None:
            self.root = node
        else:
            node.parent.children.append(node)
        if node.id is not None:
            self.nodes[node.id] = node
        return node

    def index(self, node: TreeNode, node_id: int) -> None:
        """The store has written ``node`` as ``node_id``."""
        node.id = node_id
        self.nodes[node_id] = node

    def resume_expansion(self, parent: TreeNode) -> None:
        """An expansion below ``parent`` is still in flight (a reloaded run)."""
        self._add_in_flight(parent)

    def rng_state(self) -> str:
        return json.dumps(self.rng.bit_generator.state)

    def _node(self, parent, prefix, status, terminal, goal) -> TreeNode:
        return TreeNode(None, -1, parent, prefix, status, terminal=terminal, goal=goal)

    def _successors(self, mode: Mode) -> tuple[Mode, ...]:
        if mode not in self._succ:
            self._succ[mode] = successors(mode, self.scenario)
        return self._succ[mode]

    def _draw_order(self, prefix: Prefix) -> list[int]:
        """The order of ``prefix``'s successors (``coordinator.search.ordering``); goal modes only
        when its children would sit at the depth limit and the scenario asks for it."""
        search = self.scenario.search
        at_limit = prefix.depth + 1 >= self.depth_limit
        goal_only = at_limit and search is not None and search.goal_only_at_limit
        mode = prefix.last
        return draw_order(self.rng, mode, self._successors(mode), self.scenario, goal_only)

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
            return RunStatus.EXHAUSTED, (
                f"root exhausted after {self.iterations} iterations: every "
                f"prefix up to depth {self.depth_limit} expanded or pruned"
            )
        return RunStatus.DONE, f"iteration budget of {self.budget} spent"

    # ------------------------------------------------------------ selection (eq. 17)
    def score(self, parent: TreeNode, child: TreeNode) -> float:
        """Eq. (17) with virtual loss: V̄(v,a) − β sqrt(log N(v) / (N(v,a)+1))."""
        n_parent = parent.visits + parent.in_flight
        n_child = child.visits + child.in_flight
        mean = (child.cost_sum + VIRTUAL_LOSS * child.in_flight) / max(n_child, 1)
        explore = math.sqrt(math.log(max(n_parent, 1)) / (n_child + 1))
        return mean - self.beta * explore

    def _expands_first(self, node: TreeNode) -> bool:
        """Whether ``node`` is expanded before its children are considered: it has an
        untried successor and, with progressive widening, holds fewer than ⌈k·N^α⌉."""
        return node.untried and (self.widening is None or self.widening.may_widen(node))

    def _descend(self, node: TreeNode) -> TreeNode | None:
        if node.exhausted:
            return None
        if self._expands_first(node):
            return node
        options = [c for c in node.children if c.status == NodeStatus.FEASIBLE and not c.exhausted]
        options.sort(key=lambda c: (self.score(node, c), c.seq))
        for child in options:
            found = self._descend(child)
            if found is not None:
                return found
        # widening at its bound, but no child to descend into: widen anyway (no stall)
        return node if node.untried else None

    def choose(self) -> Expand | None:
        """The next expansion by eq. (17), now in flight; None if none may start."""
        if self.budget_left <= 0 or self.root is None or self.in_flight >= self.in_flight_cap:
            return None
        node = self._descend(self.root)
        if node is None:
            return None
        mode = self._successors(node.mode)[node.order[node.next_successor]]
        node.next_successor += 1
        self._add_in_flight(node)
        return Expand(node, node.prefix.extend(mode))

    def _add_in_flight(self, node: TreeNode) -> None:
        node.pending += 1
        for n in node.path():
            n.in_flight += 1

    def _drop_in_flight(self, node: TreeNode) -> None:
        self.changes += 1
        node.pending -= 1
        for n in node.path():
            n.in_flight -= 1

    # ------------------------------------------------------------ results (eq. 13-16)
    def record_kin(self, parent: TreeNode, prefix: Prefix, result: KinematicResult) -> Recorded:
        """The child of a completed expansion; J_kin (or the penalty) backpropagated."""
        self._drop_in_flight(parent)
        j_kin = result.j_kin
        feasible = result.feasible and math.isfinite(j_kin)
        # the goal is the goal *mode* (box bottom on the tabletop); a box passing through
        # X_goal in flight (J_kin = 0) is not placed: its TO could never validate
        goal = feasible and reaches_goal(prefix, j_kin, self.scenario)
        terminal = (not feasible) or goal or prefix.depth >= self.depth_limit
        status = NodeStatus.FEASIBLE if feasible else NodeStatus.INFEASIBLE
        child = self._node(parent, prefix, status, terminal, goal)
        child.order = [] if terminal else self._draw_order(prefix)
        cost = j_kin if feasible else INFEASIBLE_COST
        child.exhausted = terminal or not child.order
        child.visits, child.cost_sum = 1, cost
        child.j_kin = j_kin if math.isfinite(j_kin) else None
        child.configurations = result.configurations if feasible and result.configurations else None
        child.reason = result.reason
        self.attach(child)
        path = parent.path()
        for n in path:
            n.visits += 1
            n.cost_sum += cost
        self.iterations += 1
        if goal:
            self.to_pending += 1
        exhausted = self._update_exhausted(parent)
        drew = bool(child.order)
        return Recorded(
            child,
            path,
            cost,
            1,
            exhausted,
            queue_to=goal,
            drew=drew,
            row=node_columns(child),
            rng_state=self.rng_state() if drew else None,
        )

    def record_kin_failed(self, parent: TreeNode, prefix: Prefix, error: str) -> Recorded:
        """A kin job failed for good: a ``failed`` child (no visit), budget spent."""
        self._drop_in_flight(parent)
        child = self._node(parent, prefix, NodeStatus.FAILED, terminal=True, goal=False)
        child.exhausted, child.reason = True, error
        self.attach(child)
        self.failed += 1
        exhausted = self._update_exhausted(parent)
        return Recorded(child, [], 0.0, 0, exhausted, row=node_columns(child))

    def record_to(self, node: TreeNode, j_to: float) -> Recorded:
        """Add J_TO (eq. 15, from the worker) to ``cost_sum`` along the path (no visit)."""
        self.to_pending -= 1
        self.changes += 1
        node.j_to = j_to
        path = node.path()
        for n in path:
            n.cost_sum += j_to
        return Recorded(node, path, j_to, 0)

    def queue_retry(self) -> None:
        """A second TO solve of a goal node was queued (``coordinator.search.retry``)."""
        self.to_pending += 1

    def record_retry(self, node: TreeNode, j_to: float) -> Recorded:
        """A retry's J_TO replaces the node's: each ``cost_sum`` on the path changes by
        the difference (no visit), as if the first solve had returned it."""
        self.to_pending -= 1
        self.changes += 1
        delta = j_to - (node.j_to if node.j_to is not None else 0.0)
        node.j_to = j_to
        path = node.path()
        for n in path:
            n.cost_sum += delta
        return Recorded(node, path, delta, 0)

    def record_to_failed(self, node: TreeNode, error: str) -> Recorded:
        """A TO job failed for good: J_TO = the penalty, the reason kept on the node."""
        node.reason = f"trajectory job failed: {error}"
        return self.record_to(node, INFEASIBLE_COST)

    def _update_exhausted(self, node: TreeNode | None) -> list[TreeNode]:
        changed = []
        while node is not None and not node.exhausted:
            done = (
                not node.untried
                and node.pending == 0
                and all(c.exhausted or c.status != NodeStatus.FEASIBLE for c in node.children)
            )
            if not done:
                break
            node.exhausted = True
            changed.append(node)
            node = node.parent
        return changed
