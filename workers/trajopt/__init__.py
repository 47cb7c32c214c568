"""Full trajectory optimisation, problem (10): multiple shooting with variable stage
durations, built once per stage count and compiled to a disk cache.

``build(scenario, sequence, configurations) -> TrajoptProblem``, ``solve(problem) ->
TrajectoryResult`` and ``solve_sequence(scenario, prefix, configurations)``; see
``docs/trajopt.md``.
"""

from locoman.workers.trajopt.solve import (
    TrajectoryResult,
    TrajoptProblem,
    build,
    export,
    solve,
    solve_sequence,
)

__all__ = ["TrajectoryResult", "TrajoptProblem", "build", "export", "solve", "solve_sequence"]
