"""A second TO solve for a goal sequence whose first one failed, from a sibling's solution.

*Siblings* are goal nodes of one run with the same parent: they share c_0..c_{K-1}
and differ in the goal mode c_K (which foot the robot ends on, whether a lifted foot
comes down as the box lands). Problem (10) starts from the node's own kinematic
configurations (eq. 8), and that interpolated warm start stalls on some goal modes
whose sibling converged. The same solve seeded with the sibling's trajectory
(``workers.trajopt.guess``) converges: on scenario 2 four such stalled
throws were solved in 8–14 s each.

Rules (beyond the paper, which solves every goal prefix once):

* A node's TO job is a *retry* when its row names ``jobs.guess_id``, the sibling
  solution whose trajectory travels in the ``Job`` as ``guess``.
* When a TO result of node v validates, every sibling of v whose solves have all
  failed, and which was never retried, gets a retry seeded with v's solution.
* When the first solve of a node fails and a sibling has already validated, the node
  gets its retry at once, seeded with the validated sibling of lowest J_TO.
* A node is retried at most once. A retry that fails seeds nothing. Its failure
  does not count twice in the tree.

A retry's result replaces the node's J_TO in the tree (``Search.record_retry``) and is
one more ``solutions`` row of the node. The shared result cache keys it by the
node's prefix *and* the guess's prefix (``GUESS_MARK``). The queries behind these
rules are ``coordinator.store.retries``; ``coordinator.owners.run`` applies them.
"""

from __future__ import annotations

#: joins a node's prefix and its guess's prefix in a retry's cache key: the guess is
#: another input of the solve (``coordinator.store.cache``)
GUESS_MARK = " <= "
