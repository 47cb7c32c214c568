"""``solve``: run IPOPT on problem (8), re-check the result, compute J_kin (eq. 14).

Decision: a prefix is feasible only when IPOPT converged *and* the independent
re-check (pinocchio + coal) accepts every constraint. When the solver fails, a
bounded retry starts once more from a crouching seed posture (cold starts from
the standing pose, warm starts from the parent's configurations, come first).
"""

from __future__ import annotations

import time

import numpy as np

from locoman.common.contact_rules import impossible_switches
from locoman.common.modes import Prefix
from locoman.common.reach import goal_centre_z
from locoman.common.results import KinematicResult
from locoman.common.robot import load_robot
from locoman.common.scenario import Scenario
from locoman.common.statics import unheld_modes
from locoman.workers.kinematic.problem import (
    Config,
    KinematicProblem,
    build,
    build_last,
    initial_configuration,
)
from locoman.workers.kinematic.recheck import recheck
from locoman.workers.kinematic.relaxed import relaxation

SUCCESS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


def goal_distance(scenario: Scenario, obj) -> float:
    """dist(box centre, X_goal) [m]: X_goal = centre in the goal region, resting on the top."""
    g = scenario.goal
    x, y, z = np.asarray(obj[:3], dtype=float)
    dx = max(g.region_x[0] - x, 0.0, x - g.region_x[1])
    dy = max(g.region_y[0] - y, 0.0, y - g.region_y[1])
    dz = z - goal_centre_z(scenario)
    return float(np.sqrt(dx * dx + dy * dy + dz * dz))


def j_kin(scenario: Scenario, obj) -> float:
    """Eq. (14) scaled to O(1): goal distance at q_d over the goal distance at q_0."""
    d0 = goal_distance(scenario, initial_configuration(scenario)[1])
    return goal_distance(scenario, obj) / max(d0, 1e-9)


def _run(problem: KinematicProblem) -> tuple[list[Config], str, int, float]:
    nlp = problem.nlp
    t0 = time.perf_counter()
    sol = nlp.solver(
        x0=problem.x0,
        p=problem.p,
        lbx=problem.lbx,
        ubx=problem.ubx,
        lbg=problem.lbg,
        ubg=problem.ubg,
    )
    elapsed = time.perf_counter() - t0
    stats = nlp.solver.stats()
    qs, objs = nlp.configs(sol["x"], problem.p)
    qs, objs = np.array(qs), np.array(objs)
    configs = list(problem.head) or [initial_configuration(problem.scenario)]
    configs += [(qs[:, i].copy(), objs[:, i].copy()) for i in range(qs.shape[1])]
    return (
        configs,
        str(stats.get("return_status", "unknown")),
        int(stats.get("iter_count", 0)),
        elapsed,
    )


def crouch_seed(scenario: Scenario) -> Config:
    """A crouching posture with the arms forward: the retry's starting point."""
    q, obj = initial_configuration(scenario)
    model = load_robot(scenario.robot.locked_joints).model
    for name, angle in (
        ("hip_pitch", -0.9),
        ("knee", 1.6),
        ("ankle_pitch", -0.7),
        ("shoulder_pitch", -0.8),
        ("elbow", 0.6),
    ):
        for side in ("left", "right"):
            jname = f"{side}_{name}_joint"
            if model.existJointName(jname):
                q[model.joints[model.getJointId(jname)].idx_q] = angle
    q[2] -= 0.25
    return q, obj


def _label(problem: KinematicProblem, attempt: int) -> str:
    if attempt > 1:
        return "crouch"
    if len(problem.head) > 1:  # build_last: q_0..q_{D-1} fixed
        return "incremental"
    return "warm" if problem.warm else "cold"


def solve(
    problem: KinematicProblem, retries: int = 1, before: tuple[str, ...] = ()
) -> KinematicResult:
    """Solve (8); feasible iff IPOPT converged and the re-check accepts (bounded retries).

    A refused prefix's ``reason`` names every attempt's status and iterations in order
    (``solver: Maximum_Iterations_Exceeded [incremental: Infeasible_Problem_Detected 9 it;
    warm: Maximum_Iterations_Exceeded 150 it; crouch: Maximum_Iterations_Exceeded 150
    it]``; ``before``: the attempts of an earlier solve of the same prefix), so which
    attempt ever rescues a prefix can be read back from the ``nodes`` table."""
    attempts, total, iters = 0, 0.0, 0
    trace = list(before)
    current = problem
    while True:
        attempts += 1
        configs, status, it, elapsed = _run(current)
        total += elapsed
        iters += it
        trace.append(f"{_label(current, attempts)}: {status} {it} it")
        check = recheck(
            problem.scenario,
            problem.robot,
            problem.prefix,
            configs,
            problem.scenario.kinematic.collision_margin,
            # q_1..q_{D-1} of a fixed head are the parent's, re-checked when it entered
            start=max(len(current.head), 1),
        )
        converged = status in SUCCESS
        if converged and check.ok:
            reason = None
            break
        reason = (
            f"solver: {status}"
            if not converged
            else "re-check failed: " + "; ".join(check.failures[:3])
        )
        if attempts > retries:
            reason += " [" + "; ".join(trace) + "]"
            break
        current = build(problem.scenario, problem.prefix, seed=crouch_seed(problem.scenario))
    return KinematicResult(
        feasible=reason is None,
        j_kin=j_kin(problem.scenario, configs[-1][1]),
        configurations=configs,
        solve_time_s=total,
        iterations=iters,
        status=status,
        max_violation=check.max_violation,
        reason=reason,
        attempts=attempts,
        warm=problem.warm,
        residuals=check.residuals,
    )


def solve_incremental(scenario: Scenario, prefix: Prefix, parent: list[Config]) -> KinematicResult:
    """Problem (8) with q_0..q_{D-1} fixed at the parent's solution (``build_last``): one
    IPOPT run on the depth-1 NLP, no retry; feasible iff converged and re-checked."""
    result = solve(build_last(scenario, prefix, parent), retries=0)
    result.solver = "incremental"
    return result


def _is_parent(scenario: Scenario, prefix: Prefix, warm_start) -> bool:
    """``warm_start`` can be a parent's solution: q_0..q_{D-1}, q_0 = x_init, depth ≥ 2."""
    if not warm_start or prefix.depth < 2 or len(warm_start) != prefix.depth:
        return False
    q0, o0 = initial_configuration(scenario)
    q, o = warm_start[0]
    return bool(np.allclose(q, q0, atol=1e-9) and np.allclose(o, o0, atol=1e-9))


def solve_prefix(
    scenario: Scenario, prefix: Prefix, warm_start: list[Config] | None = None
) -> KinematicResult:
    """Build and solve (8) for ``prefix`` (the job queue's entry point).

    ``[solver.kinematic] nlp_solver = "incremental"`` (the default) with the parent's
    configurations as ``warm_start`` (depth ≥ 2): ``solve_incremental`` first; a prefix it
    does not certify goes to the joint solve (``nlp_solver = "ipopt"``, warm-started), whose
    verdict is the result's. Before the joint solve, with ``relaxed_check`` (the default),
    a depth ≥ 2 prefix whose last-configuration relaxation (``relaxed.py``) no seed solves
    is refused (``solver = "relaxed"``). ``solve_time_s``, ``iterations`` and ``attempts``
    add up every solve. A prefix with a direct partner switch no configuration satisfies
    (``common.contact_rules.impossible_switches``) is refused without a solve, and so,
    with ``statics_check`` (the default), is one with a mode whose object cannot last a
    stage (``common.statics.unheld_modes``: one palm alone under a free box, a box that
    leaves the floor with nothing on it).
    """
    switches = impossible_switches(scenario, prefix)
    if switches:
        return refused(scenario, prefix, "switch: " + "; ".join(switches), warm_start)
    unheld = unheld_modes(scenario, prefix) if scenario.kinematic.statics_check else []
    if unheld:
        return refused(scenario, prefix, "statics: " + "; ".join(unheld), warm_start)
    spent = KinematicResult(feasible=False, j_kin=0.0, configurations=[], attempts=0)
    before: list[str] = []
    if scenario.kinematic.nlp_solver == "incremental" and _is_parent(scenario, prefix, warm_start):
        spent = solve_incremental(scenario, prefix, warm_start)
        if spent.feasible:
            return spent
        before.append(f"incremental: {spent.status} {spent.iterations} it")
    if scenario.kinematic.relaxed_check and prefix.depth >= 2:
        relaxed, trace = check_last(scenario, prefix, warm_start)
        before += trace
        if not relaxed.feasible:
            reason = "relaxed: q_D alone is infeasible [" + "; ".join(before) + "]"
            result = refused(scenario, prefix, reason, warm_start, solver="relaxed")
            result.status = relaxed.status
            return _add(_add(result, relaxed), spent)
        spent = _add(relaxed, spent)
    return _add(solve(build(scenario, prefix, warm_start), before=tuple(before)), spent)


def _add(result: KinematicResult, spent: KinematicResult) -> KinematicResult:
    """``result`` with the time, iterations and attempts of earlier solves added."""
    result.solve_time_s += spent.solve_time_s
    result.iterations += spent.iterations
    result.attempts += spent.attempts
    return result


def check_last(
    scenario: Scenario, prefix: Prefix, warm_start=None
) -> tuple[KinematicResult, list[str]]:
    """The last-configuration relaxation (``relaxed.py``) from the parent's q_{D-1} (when
    given), the standing x_init and the crouching seed, in turn; ``feasible``: some seed's
    IPOPT run converged (a necessary condition of (8), not a certificate: nothing is
    re-checked). Three seeds because one local solve can miss: in a scenario-2 tree, one
    feasible prefix's relaxation failed from q_{D-1} and the crouch but not from x_init.
    ``configurations``: q_D of the last attempt. Also the trace, an entry per attempt."""
    seeds = {"standing": initial_configuration(scenario), "crouch": crouch_seed(scenario)}
    if _is_parent(scenario, prefix, warm_start):
        seeds = {"last": warm_start[-1], **seeds}
    trace, total, iters = [], 0.0, 0
    for name, seed in seeds.items():
        configs, status, it, elapsed = _run(relaxation(scenario, prefix, seed))
        total, iters = total + elapsed, iters + it
        trace.append(f"relaxed {name}: {status} {it} it")
        if status in SUCCESS:
            break
    result = KinematicResult(
        feasible=status in SUCCESS,
        j_kin=j_kin(scenario, configs[-1][1]),
        configurations=configs[-1:],
        solve_time_s=total,
        iterations=iters,
        status=status,
        attempts=len(trace),
        solver="relaxed",
    )
    return result, trace


def refused(
    scenario: Scenario, prefix: Prefix, reason: str, warm_start=None, solver: str = "rule"
) -> KinematicResult:
    """The verdict of a prefix refused before the joint solve: infeasible, J_kin of its last
    configuration, no solve of (8) itself (``solver = "rule"``: a structural rule, 0
    iterations, 0 attempts; ``"relaxed"``: the relaxation, its iterations added). Its
    configurations keep the shape a solve's would have (q_0..q_D: the parent's, the last
    repeated, or q_0 repeated) so that a trajectory optimisation can still start from them."""
    head = list(warm_start) if _is_parent(scenario, prefix, warm_start) else []
    head = head or [initial_configuration(scenario)]
    configs = head + [head[-1]] * (prefix.depth + 1 - len(head))
    return KinematicResult(
        feasible=False,
        j_kin=j_kin(scenario, configs[-1][1]),
        configurations=configs,
        status="Not_Solved",
        reason=reason,
        attempts=0,
        solver=solver,
    )
