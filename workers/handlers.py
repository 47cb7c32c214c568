"""Job kind -> solver call. Solvers are imported lazily, inside the handler.

``real`` (the default) calls ``workers.kinematic.solve_prefix`` (problem 8) for ``kin``
jobs, ``workers.trajopt.solve_sequence`` (problem 10, from the job's ``guess`` when it
carries one) for ``to`` jobs and ``workers.simulate.simulate`` (the job's ``plan`` rolled
out in MuJoCo) for ``sim`` jobs; the solver's own result (``common.results``) becomes the
message body, with J_TO (eq. 15) set here from the scenario's w_jerk. Any exception
(including a missing solver module or a scenario digest this worker does not hold) or a
non-finite cost becomes a ``JobFailed`` with the exception's one-line message; the
coordinator retries a bounded number of times. The test solvers ``instant`` and
``sleep:SECONDS`` live in ``workers.fakes``, ``replay:TRACE`` in ``workers.replay``.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable

import numpy as np

from locoman.common.errors import SolverError
from locoman.common.messages import Job, JobFailed, KinResult, Result, SimResult, ToResult
from locoman.common.modes import Prefix
from locoman.common.results import SimulationResult
from locoman.workers.scenarios import scenario_for, w_jerk

Handler = Callable[[Job, str], Result]


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}".strip().rstrip(":")


def _arrays(configurations) -> tuple:
    return tuple(
        (np.asarray(q, dtype=float), np.asarray(p, dtype=float)) for q, p in configurations
    )


# ---------------------------------------------------------------- the real solvers
def _real_kin(job: Job, worker: str) -> KinResult:
    from locoman.workers.kinematic import solve_prefix

    scenario = scenario_for(job)
    prefix = Prefix.parse(job.prefix, scenario)
    warm = list(job.configurations) if job.configurations else None
    r = solve_prefix(scenario, prefix, warm_start=warm)
    if r.feasible and not math.isfinite(r.j_kin):
        raise SolverError(f"kinematic solver returned a non-finite J_kin ({r.j_kin})")
    configurations = _arrays(r.configurations) if r.feasible else ()
    body = dataclasses.replace(r, configurations=configurations)
    return KinResult(job_id=job.job_id, attempt=job.attempt, worker=worker, result=body)


def _real_to(job: Job, worker: str) -> ToResult:
    from locoman.workers.trajopt import solve_sequence

    scenario = scenario_for(job)
    prefix = Prefix.parse(job.prefix, scenario)
    # a retry carries a sibling's solution (coordinator.search.retry): then it is the warm start
    r = solve_sequence(scenario, prefix, list(job.configurations or ()), guess=job.guess)
    if r.validated and not (math.isfinite(r.j_res) and math.isfinite(r.j_jerk)):
        raise SolverError(
            f"trajectory optimisation returned non-finite costs "
            f"(J_res={r.j_res}, J_jerk={r.j_jerk})"
        )
    r.with_j_to(w_jerk(scenario))
    return ToResult(job_id=job.job_id, attempt=job.attempt, worker=worker, result=r)


def _real_sim(job: Job, worker: str) -> SimResult:
    import mujoco

    from locoman.workers.simulate import SETTLE_S, simulate

    plan = sim_plan(job)
    sim = simulate(plan, settle=SETTLE_S)
    v = sim.verdict
    body = SimulationResult(
        executed=v.executed,
        first_failure=v.first_failure or "",
        criteria={k: bool(x) for k, x in v.held.items()},
        figures={k: float(x) for k, x in dataclasses.asdict(v.figures).items()},
        wall_time_s=sim.wall_time_s,
        engine=f"mujoco {mujoco.__version__}",
        trajectory=sim.trajectory,
    )
    return SimResult(job_id=job.job_id, attempt=job.attempt, worker=worker, result=body)


def sim_plan(job: Job):
    """The plan a sim job rolls out; SolverError when the job carries none."""
    if job.plan is None:
        raise SolverError(f"sim job {job.job_id} carries no plan to roll out")
    return job.plan


_REAL: dict[str, Handler] = {"kin": _real_kin, "to": _real_to, "sim": _real_sim}


def _real(job: Job, worker: str) -> Result:
    return _REAL[job.kind](job, worker)


def resolve(solver: str) -> Handler:
    """``real`` | ``instant`` | ``sleep:SECONDS`` | ``replay:TRACE[,speed=X][,seed=S]`` -> the
    handler; SolverError otherwise."""
    if solver == "real":
        return _real
    from locoman.workers import fakes

    fake = fakes.resolve(solver)
    if fake is None:
        raise SolverError(
            f"unknown --solver {solver!r}; valid: real, instant, sleep:SECONDS, replay:TRACE"
        )
    return fake


def run_job(handler: Handler, job: Job, worker: str) -> Result:
    """Call the handler; any exception becomes ``JobFailed`` with a one-line reason."""
    t0 = time.perf_counter()
    try:
        return handler(job, worker)
    except Exception as exc:
        return JobFailed(
            job_id=job.job_id,
            attempt=job.attempt,
            worker=worker,
            error=_one_line(exc),
            elapsed_s=time.perf_counter() - t0,
        )
