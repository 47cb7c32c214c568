"""Progressive widening: how many children a node of the MCTS may hold.

The paper's rule (``[search] expansion = "full"``) tries all |Γ(c_d)| successors of a
node before selection descends below it, so depth 3 needs hundreds of iterations.
*Progressive widening* (Coulom 2007; Chaslot et al. 2008, "Progressive strategies for
Monte-Carlo tree search") lets a node v hold at most ⌈k·N(v)^α⌉ children:

- N(v) is v's completed visits (``TreeNode.visits``; in-flight expansions are *not*
  visits here), and the children v holds are its tried successors
  (``TreeNode.next_successor``: results in and those still in flight, so W parallel
  selections cannot widen a node ahead of its results) less those found infeasible. A
  refused successor is not an action of the tree (it can never be descended into), so
  it takes no slot: counting it would starve a node whose first
  successors were cheap refusals (the root of scenario 1 tries 10 goal modes the
  direct-switch rule refuses and 10 one-palm holds the statics rule refuses).
- Below the bound a node with untried successors is expanded, as under "full"; at the
  bound selection descends by eq. (17) as usual; ``coordinator.search.mcts`` expands a node
  beyond the bound only when no child can be descended into (the search never stalls).

k = 1, α = 0.5 (the defaults) is the usual choice: v holds ⌈√N(v)⌉ children.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from locoman.common.scenario import SearchSettings
from locoman.common.statuses import NodeStatus
from locoman.coordinator.search.tree import TreeNode


@dataclass(frozen=True)
class Widening:
    """The rule "a node v may hold at most ⌈k·N(v)^α⌉ children"."""

    k: float = 1.0
    alpha: float = 0.5

    @classmethod
    def of(cls, settings: SearchSettings | None) -> Widening | None:
        """The scenario's rule; None for ``expansion = "full"`` (the paper's rule)."""
        if settings is None or settings.expansion != "widening":
            return None
        return cls(settings.widening_k, settings.widening_alpha)

    def limit(self, visits: int) -> int:
        """⌈k·N^α⌉: how many children a node of ``visits`` completed visits may hold."""
        return math.ceil(self.k * visits**self.alpha)

    @staticmethod
    def held(node: TreeNode) -> int:
        """The children ``node`` holds: tried successors, in flight or not, less those
        found infeasible."""
        refused = sum(1 for c in node.children if c.status == NodeStatus.INFEASIBLE)
        return node.next_successor - refused

    def may_widen(self, node: TreeNode) -> bool:
        """Whether ``node`` holds fewer children than the bound (a new one may be tried)."""
        return self.held(node) < self.limit(node.visits)
