"""Sequential kinematic feasibility, problem (8) with transition consistency (9a, 9b).

``build(scenario, prefix, warm_start=None)`` then ``solve(problem) -> KinematicResult``;
``solve_prefix`` does both. See ``nlp`` (the shared parametric NLP), ``problem``
(per-prefix numbers), ``recheck`` (pinocchio + coal verdict) and ``solve``.
"""

from locoman.workers.kinematic.problem import KinematicProblem, build, initial_configuration
from locoman.workers.kinematic.solve import (
    KinematicResult,
    goal_distance,
    j_kin,
    solve,
    solve_prefix,
)

__all__ = [
    "KinematicProblem",
    "KinematicResult",
    "build",
    "goal_distance",
    "initial_configuration",
    "j_kin",
    "solve",
    "solve_prefix",
]
