"""What a solver result must hold before the tree may record it.

The tree backs a TO result's J_TO (eq. 15) up its path, so it must be finite; a
feasible kinematic result read back from the result cache must have a finite J_kin
(a worker's is checked by its solver). Asked of a worker's result (``coordinator.queue.
gate``) and of a cached one (``coordinator.store.cache``).
"""

from __future__ import annotations

import math

from common.results import KinematicResult, TrajectoryResult
from common.statuses import JobKind


def unusable(kind: str, result: KinematicResult | TrajectoryResult) -> str | None:
    """Why a result of a ``kind`` job cannot be applied, or None."""
    if kind == JobKind.TO and not (result.j_to is not None and math.isfinite(result.j_to)):
        return "a trajectory result without a finite J_TO"
    return None


def unusable_stored(kind: str, result: KinematicResult | TrajectoryResult) -> str | None:
    """``unusable``, and a feasible kinematic result must have a finite J_kin."""
    problem = unusable(kind, result)
    if problem is None and kind == JobKind.KIN and result.feasible:
        if not math.isfinite(result.j_kin):
            return "a feasible kinematic result without a finite J_kin"
    return problem
