"""Job kind -> solver call. Solvers are imported lazily, inside the handler.

``real`` (the default) calls ``workers.kinematic.solve_prefix`` (problem 8) for ``kin``
jobs and ``workers.trajopt.solve_sequence`` (problem 10) for ``to`` jobs. Any exception
(including a missing solver module) or a non-finite cost becomes a ``JobFailed`` with
the exception's one-line message; the coordinator retries a bounded number of times.

``instant`` and ``sleep:SECONDS`` exist only for tests and benchmarks of the job
queue: they return a deterministic pseudo-cost derived from the prefix text without
solving anything (``sleep`` waits first, to simulate long jobs). Never the default.
"""

from __future__ import annotations

import hashlib
import math
import time
from collections.abc import Callable
from functools import lru_cache

import numpy as np

from common.errors import SolverError
from common.messages import Job, JobFailed, KinResult, Result, ToResult
from common.modes import Prefix, is_goal_mode
from common.scenario import Scenario
from common.scenario_files import parse_scenario

Handler = Callable[[Job, str], Result]


@lru_cache(maxsize=8)
def _scenario(text: str, name: str) -> Scenario:
    return parse_scenario(text, source=name)


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}".strip().rstrip(":")


def _arrays(configurations) -> tuple:
    return tuple(
        (np.asarray(q, dtype=float), np.asarray(p, dtype=float)) for q, p in configurations
    )


# ---------------------------------------------------------------- the real solvers
def _real_kin(job: Job, worker: str) -> KinResult:
    from workers.kinematic import solve_prefix

    scenario = _scenario(job.scenario_text, job.scenario_name)
    prefix = Prefix.parse(job.prefix, scenario)
    warm = list(job.configurations) if job.configurations else None
    r = solve_prefix(scenario, prefix, warm_start=warm)
    if r.feasible and not math.isfinite(r.j_kin):
        raise SolverError(f"kinematic solver returned a non-finite J_kin ({r.j_kin})")
    return KinResult(
        job_id=job.job_id,
        attempt=job.attempt,
        worker=worker,
        feasible=bool(r.feasible),
        j_kin=float(r.j_kin),
        configurations=_arrays(r.configurations) if r.feasible else (),
        solve_time_s=float(r.solve_time_s),
        iterations=int(r.iterations),
        status=str(r.status),
        max_violation=float(r.max_violation),
        reason=None if r.reason is None else str(r.reason),
    )


def _real_to(job: Job, worker: str) -> ToResult:
    from workers.trajopt import solve_sequence

    scenario = _scenario(job.scenario_text, job.scenario_name)
    prefix = Prefix.parse(job.prefix, scenario)
    r = solve_sequence(scenario, prefix, list(job.configurations or ()))
    if r.converged and not (math.isfinite(r.j_res) and math.isfinite(r.j_jerk)):
        raise SolverError(
            f"trajectory optimisation returned non-finite costs "
            f"(J_res={r.j_res}, J_jerk={r.j_jerk})"
        )
    trajectory = None
    if r.trajectory is not None:  # a common.trajectory.Trajectory
        trajectory = r.trajectory.to_arrays()
    return ToResult(
        job_id=job.job_id,
        attempt=job.attempt,
        worker=worker,
        converged=bool(r.converged),
        valid=bool(r.valid),
        j_res=float(r.j_res),
        j_jerk=float(r.j_jerk),
        durations=tuple(float(d) for d in r.durations),
        trajectory=trajectory,
        solve_time_s=float(r.solve_time_s),
        iterations=int(r.iterations),
        status=str(r.status),
        residuals={str(k): float(v) for k, v in (r.residuals or {}).items()},
    )


# ---------------------------------------------------------------- test/bench only
def _hash(text: str) -> int:
    return int(hashlib.sha256(text.encode()).hexdigest()[:12], 16)


def _instant_kin(job: Job, worker: str) -> KinResult:
    """Pseudo problem (8): 80 % feasible, J_kin in [0.05, 0.95], 0 at a goal mode."""
    scenario = _scenario(job.scenario_text, job.scenario_name)
    prefix = Prefix.parse(job.prefix, scenario, check_chain=False)
    h = _hash(job.prefix)
    feasible = h % 5 != 0
    j_kin = 0.0 if is_goal_mode(prefix.last, scenario) else 0.05 + (h % 1000) / 1110.0
    configs = tuple(
        (np.full(3, float(i)), np.array([0, 0, 0.1, 0, 0, 0, 1.0]))
        for i in range(len(prefix.modes))
    )
    return KinResult(
        job_id=job.job_id,
        attempt=job.attempt,
        worker=worker,
        feasible=feasible,
        j_kin=j_kin,
        configurations=configs if feasible else (),
        solve_time_s=0.0,
        iterations=0,
        status="instant",
        max_violation=0.0,
        reason=None if feasible else "instant: pseudo-infeasible",
    )


def _instant_to(job: Job, worker: str) -> ToResult:
    """Pseudo problem (10): two in three converge, with a motionless trajectory that has the
    file contract's fields and shapes (not physics: the instant solver validates nothing)."""
    h = _hash(job.prefix)
    converged = h % 3 != 0
    k = len(job.prefix.split(";")) - 1
    trajectory = _still_trajectory(job, k) if converged else None
    return ToResult(
        job_id=job.job_id,
        attempt=job.attempt,
        worker=worker,
        converged=converged,
        valid=converged,
        j_res=0.0 if converged else 1.0,
        j_jerk=float(h % 100),
        durations=tuple([0.5] * k),
        trajectory=trajectory,
        solve_time_s=0.0,
        iterations=0,
        status="instant",
        residuals={"dynamics": 0.0},
    )


def _still_trajectory(job: Job, stages: int) -> dict[str, np.ndarray]:
    from common.robot import load_robot

    scenario = _scenario(job.scenario_text, job.scenario_name)
    robot = load_robot(scenario.robot.locked_joints)
    q0 = np.array(robot.q_standing)
    n, m = 2 * stages, len(scenario.active)
    box = np.array([*scenario.box.initial_position, 0.0, 0.0, 0.0, 1.0])
    return {
        "t": np.linspace(0.0, 0.5 * stages, n + 1),
        "q": np.tile(q0, (n + 1, 1)),
        "v": np.zeros((n + 1, q0.size - 1)),
        "h": np.zeros((n + 1, 6)),
        "object_pose": np.tile(box, (n + 1, 1)),
        "object_twist": np.zeros((n + 1, 6)),
        "wrenches": np.zeros((n, m, 6)),
        "contact_points": np.zeros((n, m, 3)),
        "interfaces": np.array(scenario.active),
        "mode_index": np.repeat(np.arange(stages), 2),
        "modes": np.array(job.prefix.split(";")),
        "durations": np.full(stages, 0.5),
        "scenario": np.array(job.scenario_text),
        "joint_names": np.array(robot.joint_names),
    }


def _instant(job: Job, worker: str) -> Result:
    return _instant_kin(job, worker) if job.kind == "kin" else _instant_to(job, worker)


def _real(job: Job, worker: str) -> Result:
    return _real_kin(job, worker) if job.kind == "kin" else _real_to(job, worker)


def resolve(solver: str) -> Handler:
    """``real`` | ``instant`` | ``sleep:SECONDS`` -> the handler; SolverError otherwise."""
    if solver == "real":
        return _real
    if solver == "instant":
        return _instant
    if solver.startswith("sleep:"):
        try:
            seconds = float(solver.split(":", 1)[1])
        except ValueError:
            seconds = -1.0
        if not seconds >= 0:
            raise SolverError(f"--solver {solver!r}: expected sleep:SECONDS with SECONDS >= 0")

        def _sleep(job: Job, worker: str) -> Result:
            time.sleep(seconds)
            return _instant(job, worker)

        return _sleep
    raise SolverError(f"unknown --solver {solver!r}; valid: real, instant, sleep:SECONDS")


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
