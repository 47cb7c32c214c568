"""One timed problem-(8) solve and its figures, shared by the kinematic benches."""

from __future__ import annotations

import time

from locoman.common.modes import Prefix
from locoman.common.scenario import Scenario
from locoman.workers.kinematic import solve_prefix


def timed_solve(scenario: Scenario, prefix: Prefix, warm_start=None):
    """``solve_prefix`` timed: (the result, its figures: wall [s] including build,
    re-check, retries and fallback, IPOPT's own time [s], iterations, attempts, verdict,
    J_kin, solver and reason)."""
    t0 = time.perf_counter()
    r = solve_prefix(scenario, prefix, warm_start=warm_start)
    figures = {
        "wall_s": time.perf_counter() - t0,
        "ipopt_s": r.solve_time_s,
        "iterations": r.iterations,
        "attempts": r.attempts,
        "feasible": r.feasible,
        "j_kin": r.j_kin,
        "solver": r.solver,
        "reason": r.reason,
    }
    return r, figures
