"""In-memory tree nodes of the MCTS (prefixes s_d, eq. 11) and the tree's decisions.

The tree (``coordinator.search.mcts``) answers with decisions — ``Expand`` (queue a kin job
for this child prefix) and ``Recorded`` (what a result changed: the new or updated
node, the path whose visits and costs moved, the nodes that became exhausted, whether
a TO job is due) — and ``coordinator.owners.run`` turns them into rows.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any

from locoman.common.modes import Mode, Prefix
from locoman.common.results import Configurations
from locoman.common.statuses import NodeStatus


@dataclass(eq=False)
class TreeNode:
    """One node: its prefix, MCTS statistics and in-flight bookkeeping. ``id`` is the
    store's (None until the recorder has written the node)."""

    id: int | None
    seq: int  # creation order within the tree: the tie-break of eq. (17)
    parent: TreeNode | None
    prefix: Prefix
    status: NodeStatus
    terminal: bool
    goal: bool
    visits: int = 0
    cost_sum: float = 0.0
    j_kin: float | None = None
    j_to: float | None = None
    order: list[int] = field(default_factory=list)
    next_successor: int = 0
    configurations: Configurations | None = None
    exhausted: bool = False
    reason: str | None = None
    children: list[TreeNode] = field(default_factory=list)
    pending: int = 0  # in-flight expansions of this node's own successors
    in_flight: int = 0  # in-flight expansions at or below this node (virtual loss)

    @property
    def depth(self) -> int:
        return self.prefix.depth

    @property
    def mode(self) -> Mode:
        return self.prefix.last

    @property
    def untried(self) -> bool:
        return not self.terminal and self.next_successor < len(self.order)

    def path(self) -> list[TreeNode]:
        """Root .. self."""
        out, node = [], self
        while node is not None:
            out.append(node)
            node = node.parent
        return out[::-1]


@dataclass(frozen=True)
class Expand:
    """Decision: expand ``parent`` with the child ``prefix`` (queue its kin job)."""

    parent: TreeNode
    prefix: Prefix


@dataclass(frozen=True)
class Recorded:
    """Decision: a result is in. ``node`` is the new child (kin) or the TO node; every
    node of ``path`` gained ``visits`` and ``cost``; ``exhausted`` lists the nodes that
    just became exhausted; ``queue_to``: ``node`` reached the goal, queue its TO job;
    ``drew``: the generator advanced (its state must be saved)."""

    node: TreeNode
    path: list[TreeNode]
    cost: float
    visits: int
    exhausted: list[TreeNode] = field(default_factory=list)
    queue_to: bool = False
    drew: bool = False
    row: dict[str, Any] | None = None  # a new node's columns (``node_columns``)
    rng_state: str | None = None  # the generator's state after a draw (``drew``)


def node_columns(node: TreeNode) -> dict[str, Any]:
    """The ``nodes`` columns the tree decides for ``node``: where it hangs, its mode and
    prefix, status, statistics and successor order (not its run, kin job or kinematic
    result, which the recorder adds)."""
    return dict(
        parent_id=node.parent.id if node.parent is not None else None,
        depth=node.depth,
        mode=node.mode.format(),
        prefix=node.prefix.format(),
        status=node.status,
        terminal=node.terminal,
        goal=node.goal,
        exhausted=node.exhausted,
        visits=node.visits,
        cost_sum=node.cost_sum,
        successor_order=json.dumps(node.order),
        next_successor=node.next_successor,
        reason=node.reason,
    )
