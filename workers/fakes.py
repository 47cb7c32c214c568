"""Test solvers of the job queue: ``instant`` and ``sleep:SECONDS``. Never the default.

(``replay:TRACE``, the third, answers from a recorded run: ``workers.replay``.)

They exist only for tests and benchmarks of the job queue: they return a deterministic
pseudo-result derived from the prefix text without solving anything (``sleep`` waits
first, to simulate long jobs). Their results have the real solvers' types
(``common.results``) with ``solver = "instant"``; a fake rollout (``sim`` job) says
``engine = "instant (fake, no physics)"``.
"""

from __future__ import annotations

import hashlib
import time
from collections.abc import Callable

import numpy as np

from locoman.common.errors import SolverError
from locoman.common.messages import Job, KinResult, Result, SimResult, ToResult
from locoman.common.modes import Prefix, is_goal_mode
from locoman.common.results import (
    FAKE_SOLVERS,
    KinematicResult,
    SimulationResult,
    TrajectoryResult,
)
from locoman.common.trajectory import Trajectory
from locoman.workers.scenarios import scenario_for, w_jerk
from locoman.workers.simulate.verdict import CRITERIA

Handler = Callable[[Job, str], Result]


def _hash(text: str) -> int:
    return int(hashlib.sha256(text.encode()).hexdigest()[:12], 16)


def instant_kin(job: Job, worker: str) -> KinResult:
    """Pseudo problem (8): 80 % feasible, J_kin in [0.05, 0.95], 0 at a goal mode."""
    scenario = scenario_for(job)
    prefix = Prefix.parse(job.prefix, scenario, check_chain=False)
    h = _hash(job.prefix)
    feasible = h % 5 != 0
    j_kin = 0.0 if is_goal_mode(prefix.last, scenario) else 0.05 + (h % 1000) / 1110.0
    configs = tuple(
        (np.full(3, float(i)), np.array([0, 0, 0.1, 0, 0, 0, 1.0]))
        for i in range(len(prefix.modes))
    )
    result = KinematicResult(
        feasible=feasible,
        j_kin=j_kin,
        configurations=configs if feasible else (),
        status="instant",
        reason=None if feasible else "instant: pseudo-infeasible",
        solver=FAKE_SOLVERS[0],
    )
    return KinResult(job_id=job.job_id, attempt=job.attempt, worker=worker, result=result)


def instant_to(job: Job, worker: str) -> ToResult:
    """Pseudo problem (10): two in three validate, with a motionless trajectory that has
    the file contract's fields and shapes (not physics: the instant solver checks nothing)."""
    h = _hash(job.prefix)
    validated = h % 3 != 0
    k = len(job.prefix.split(";")) - 1
    result = TrajectoryResult(
        validated=validated,
        valid=validated,
        j_res=0.0 if validated else 1.0,
        j_jerk=float(h % 100),
        durations=[0.5] * k,
        trajectory=still_trajectory(job, k) if validated else None,
        status="instant",
        residuals={"dynamics": 0.0},
        solver=FAKE_SOLVERS[0],
    )
    result.with_j_to(w_jerk(scenario_for(job)))
    return ToResult(job_id=job.job_id, attempt=job.attempt, worker=worker, result=result)


def still_trajectory(job: Job, stages: int) -> Trajectory:
    """The robot standing and the box at rest for ``stages`` stages of 0.5 s."""
    from locoman.common.robot import load_robot

    scenario = scenario_for(job)
    robot = load_robot(scenario.robot.locked_joints)
    q0 = np.array(robot.q_standing)
    n, m = 2 * stages, len(scenario.active)
    box = np.array([*scenario.box.initial_position, 0.0, 0.0, 0.0, 1.0])
    return Trajectory(
        t=np.linspace(0.0, 0.5 * stages, n + 1),
        q=np.tile(q0, (n + 1, 1)),
        v=np.zeros((n + 1, q0.size - 1)),
        h=np.zeros((n + 1, 6)),
        object_pose=np.tile(box, (n + 1, 1)),
        object_twist=np.zeros((n + 1, 6)),
        wrenches=np.zeros((n, m, 6)),
        contact_points=np.zeros((n, m, 3)),
        interfaces=tuple(scenario.active),
        mode_index=np.repeat(np.arange(stages), 2),
        modes=tuple(job.prefix.split(";")),
        durations=np.full(stages, 0.5),
        scenario=scenario.text,
        joint_names=tuple(robot.joint_names),
    )


FAKE_ENGINE = "instant (fake, no physics)"
#: the rollout criteria a fake verdict judges: the real ones
FAKE_CRITERIA = CRITERIA
FAKE_CRITERIA = (
    "box_on_table",
    "box_in_goal",
    "box_upright",
    "box_at_rest",
    "robot_stands",
    "floor_contacts",
    "table_contacts",
    "saturation",
)


def instant_sim(job: Job, worker: str) -> SimResult:
    """Pseudo rollout (no physics, nothing simulated): three in four plans 'execute', the
    others fail one criterion chosen from the prefix; the 'simulated' motion is the plan
    itself and every figure 0. A job without a plan fails, as the real rollout does."""
    from locoman.workers.handlers import sim_plan

    plan = sim_plan(job)
    h = _hash("sim:" + job.prefix)
    failing = None if h % 4 else FAKE_CRITERIA[h % len(FAKE_CRITERIA)]
    result = SimulationResult(
        executed=failing is None,
        first_failure=failing or "",
        criteria={name: name != failing for name in FAKE_CRITERIA},
        figures={"box_final_speed": 0.0, "peak_torque_ratio": 0.0},
        engine=FAKE_ENGINE,
        trajectory=plan,
    )
    return SimResult(job_id=job.job_id, attempt=job.attempt, worker=worker, result=result)


_INSTANT: dict[str, Handler] = {"kin": instant_kin, "to": instant_to, "sim": instant_sim}


def instant(job: Job, worker: str) -> Result:
    return _INSTANT[job.kind](job, worker)


def resolve(solver: str) -> Handler | None:
    """``instant`` | ``sleep:SECONDS`` | ``replay:TRACE[,speed=X][,seed=S]`` -> the handler;
    None for any other name."""
    if solver == "instant":
        return instant
    if solver.startswith("replay:"):
        from locoman.workers import replay

        return replay.resolve(solver)
    if not solver.startswith("sleep:"):
        return None
    try:
        seconds = float(solver.split(":", 1)[1])
    except ValueError:
        seconds = -1.0
    if not seconds >= 0:
        raise SolverError(f"--solver {solver!r}: expected sleep:SECONDS with SECONDS >= 0")

    def sleep(job: Job, worker: str) -> Result:
        time.sleep(seconds)
        return instant(job, worker)

    return sleep
