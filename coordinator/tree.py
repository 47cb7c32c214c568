"""In-memory tree nodes of the MCTS (prefixes s_d, eq. 11) and selected expansions."""

from __future__ import annotations

from dataclasses import dataclass, field

from common.messages import Configurations
from common.modes import Mode


@dataclass(eq=False)
class TreeNode:
    """In-memory mirror of one ``nodes`` row plus in-flight bookkeeping."""

    id: int
    parent: TreeNode | None
    depth: int
    mode: Mode
    prefix: str
    status: str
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
    children: list[TreeNode] = field(default_factory=list)
    pending: int = 0  # in-flight expansions of this node's own successors
    in_flight: int = 0  # in-flight expansions at or below this node (virtual loss)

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
class Expansion:
    """A selected expansion: the queued kin job for ``prefix`` below ``parent``."""

    job_id: int
    parent: TreeNode
    prefix: str
