"""What a solver result must hold before the tree may record it.

The tree backs a TO result's J_TO (eq. 15) up its path, so it must be finite. Asked of
a worker's result (``coordinator.queue.gate``) and of a cached one
(``coordinator.store.cache``, which also asks a stored kinematic result for a finite
J_kin).
"""

from __future__ import annotations

import math

from locoman.common.results import KinematicResult, TrajectoryResult
from locoman.common.statuses import JobKind


def unusable(kind: str, result: KinematicResult | TrajectoryResult) -> str | None:
    """Why a result of a ``kind`` job cannot be applied, or None."""
    if kind == JobKind.TO and not (result.j_to is not None and math.isfinite(result.j_to)):
        return "a trajectory result without a finite J_TO"
    return None
