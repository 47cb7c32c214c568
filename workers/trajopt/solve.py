"""Solve problem (10) for one contact-mode sequence and check the result.

``build(scenario, sequence, configurations) -> TrajoptProblem`` (cheap once the
K-stage transcription is cached in this process or on disk), ``solve(problem) ->
TrajectoryResult`` and ``solve_sequence`` (both). A solution counts as
``converged`` only when IPOPT succeeded *and* ``workers.validate`` accepts the
exported trajectory. J_res is the largest constraint violation (inf-norm, [m, rad,
N]) at the end of the solve; J_jerk = Σ_i ‖(a_{i+1} − a_i)/dt_i‖² over the robot's
accelerations a_i = (v_{i+1} − v_i)/dt_i (eq. 15) [rad²/s⁶].
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from locoman.common.modes import Prefix
from locoman.common.results import TrajectoryResult, encode_history
from locoman.common.scenario import Scenario
from locoman.common.trajectory import Trajectory
from locoman.workers.runtime import configure_solver_process
from locoman.workers.trajopt import nlp_solvers
from locoman.workers.trajopt.export import export, jerk
from locoman.workers.trajopt.guess import check_guess, from_trajectory
from locoman.workers.trajopt.ipopt_options import ipopt_options
from locoman.workers.trajopt.problem import Bounds, sequence_bounds
from locoman.workers.trajopt.stall import row_violation
from locoman.workers.trajopt.transcription import Transcription, build_transcription
from locoman.workers.trajopt.warmstart import WarmStart, warm_start

_CACHE: dict[tuple, Transcription] = {}


def structure_key(scenario: Scenario, K: int, knots: int, compile_: bool) -> tuple:
    """What a transcription depends on: interfaces, allowed contacts, robot, K, knots."""
    ifaces = tuple((i.name, i.active, i.body, i.frame, i.face) for i in scenario.interfaces)
    allowed = tuple(sorted(scenario.allowed.items()))
    return (ifaces, allowed, scenario.robot.urdf, scenario.robot.locked_joints, K, knots, compile_)


def transcription(
    scenario: Scenario,
    K: int,
    compile_: bool = True,
    options: dict | None = None,
    warm_options: dict | None = None,
) -> Transcription:
    """The process-wide cached NLP for K stages (built, or loaded from disk, once).

    ``options`` override single IPOPT options of both phases (over the scenario's
    ``ipopt_options`` and the NLP solver's, which ``_run`` applies per solve: the cached
    transcription holds no scenario settings), ``warm_options`` those of the
    warm-started phase 2 (``ipopt_options.WARM_START``).
    """
    configure_solver_process()
    knots = scenario.trajopt.knots_per_stage
    extra = tuple(sorted((options or {}).items()))
    warm_extra = tuple(sorted((warm_options or {}).items()))
    key = (*structure_key(scenario, K, knots, compile_), extra, warm_extra)
    if key not in _CACHE:
        _CACHE[key] = build_transcription(
            scenario, K, knots, compile_, dict(extra), dict(warm_extra) or None
        )
        _CACHE[key].nlp["overrides"] = dict(extra)
    return _CACHE[key]


@dataclass
class TrajoptProblem:
    """A sequence ready to solve: transcription, warm start and bounds."""

    scenario: Scenario
    prefix: Prefix
    transcription: Transcription
    warm: WarmStart
    bounds: Bounds
    build_s: float
    x0: np.ndarray | None = None  # override of the initial guess (e.g. a previous solution)
    #: where ``warm`` came from: ``kinematic`` (c_0..c_K) or ``guess`` (a solved trajectory)
    warm_source: str = "kinematic"


def build(
    scenario: Scenario,
    sequence: Prefix,
    kinematic_configurations=None,
    durations=None,
    compile_: bool = True,
    options: dict | None = None,
    warm_options: dict | None = None,
    guess: Trajectory | None = None,
) -> TrajoptProblem:
    """Problem (10) for ``sequence`` warm-started from c_0..c_K's configurations, or
    from ``guess``, a solved trajectory of a sibling sequence (``guess.from_trajectory``:
    same K and knots; then no configurations are needed).

    The start x_init is always the scenario's (standing robot, box at its initial
    pose, at rest); ``kinematic_configurations[0]`` is only checked for its length.
    ``options``: IPOPT options that override ``ipopt_options`` (their own cached NLP);
    ``warm_options``: the same for phase 2 only.
    """
    t0 = time.perf_counter()
    if guess is None and len(kinematic_configurations or ()) != sequence.depth + 1:
        raise ValueError(
            f"need {sequence.depth + 1} configurations (c_0..c_K), got "
            f"{len(kinematic_configurations or ())}"
        )
    if guess is not None:  # before the (possibly slow) transcription
        check_guess(guess, scenario, sequence, scenario.trajopt.knots_per_stage)
    tr = transcription(scenario, sequence.depth, compile_, options, warm_options)
    if guess is not None:
        ws = from_trajectory(scenario, sequence, guess, tr.pieces.robot, tr.knots)
    else:
        from locoman.workers.kinematic import initial_configuration

        configs = [initial_configuration(scenario), *list(kinematic_configurations)[1:]]
        ws = warm_start(scenario, sequence, configs, tr.pieces.robot, tr.knots, durations)
    bounds = sequence_bounds(tr, scenario, sequence, ws)
    source = "kinematic" if guess is None else "guess"
    build_s = time.perf_counter() - t0
    return TrajoptProblem(scenario, sequence, tr, ws, bounds, build_s, warm_source=source)


def solve(
    problem: TrajoptProblem, free_durations: bool = True, nlp_solver: str | None = None
) -> TrajectoryResult:
    """Solve with ``nlp_solver`` (default: the scenario's ``[solver.trajopt] nlp_solver``,
    ``nlp_solvers.NLP_SOLVERS``); a solve that ends without a verdict is solved again by
    the solver's fallback, whose result then carries ``timings["fallback_*"]`` (the first
    attempt's solver, status, iterations and time [s]) and counts both times and
    iterations.
    """
    spec = nlp_solvers.nlp_solver(nlp_solver or problem.scenario.trajopt.nlp_solver)
    first = _two_phase(problem, spec, free_durations)
    if spec.fallback is None or not nlp_solvers.needs_fallback(first.status):
        return first
    second = _two_phase(problem, nlp_solvers.nlp_solver(spec.fallback), free_durations)
    second.timings = dict(  # flat scalars: timings travel in the ToResult message
        second.timings,
        fallback_phase1_violation=first.timings["phase1_violation"],
        fallback_solver=spec.name,
        fallback_status=first.status,
        fallback_iterations=first.iterations,
        fallback_s=first.solve_time_s,
    )
    second.iterations += first.iterations
    second.solve_time_s += first.solve_time_s
    return second


def _two_phase(
    problem: TrajoptProblem, spec: nlp_solvers.NlpSolver, free_durations: bool
) -> TrajectoryResult:
    """Run IPOPT in two phases, export the trajectory and validate it.

    Phase 1 holds every stage duration T_k [s] at the warm start's (a regularised
    feasibility problem that converges from the interpolated guess); phase 2 frees
    T_k ∈ [T_min, T_max] (the w_T Σ T_k term of eq. 10 now acts) and starts from
    phase 1's solution. The result is phase 2's if it converged, else phase 1's
    (``timings["phase"]`` says which); ``iterations`` and ``solve_time_s`` count both.
    ``free_durations=False`` stops after phase 1.
    """
    x0 = problem.bounds.x0 if problem.x0 is None else problem.x0
    # phase 1 that only feeds phase 2 stops early (``NlpSolver.phase1_options``)
    early = free_durations and bool(spec.phase1_options)
    fixed = _run(problem, spec, x0, free=False, early=early)
    fixed.timings["phase1_violation"] = fixed.timings.pop("violation")
    if not free_durations or not fixed.converged:
        return fixed
    free = _run(problem, spec, fixed.x, free=True, lam=fixed.lam, early=early)
    free.timings["phase2_violation"] = free.timings.pop("violation")
    phases = dict(
        phase1_iterations=fixed.iterations,
        phase1_s=fixed.solve_time_s,
        phase1_status=fixed.status,
        phase2_iterations=free.iterations,
        phase2_s=free.solve_time_s,
        phase2_status=free.status,
    )
    best = free if free.converged else fixed
    best.iterations = phases["phase1_iterations"] + phases["phase2_iterations"]
    best.solve_time_s = phases["phase1_s"] + phases["phase2_s"]
    histories = {k: r.timings[k] for r in (fixed, free) for k in r.timings if "violation" in k}
    best.timings = dict(best.timings, phase=2 if best is free else 1, **phases, **histories)
    return best


def _run(
    problem: TrajoptProblem,
    spec: nlp_solvers.NlpSolver,
    x0: np.ndarray,
    free: bool,
    lam=None,
    early: bool = False,
) -> TrajectoryResult:
    """One IPOPT solve from ``x0`` (durations free or held at x0's), validated; with
    ``lam`` = (λ_g, λ_x) of a previous solve, IPOPT starts warm from them too. With
    ``early`` the cold solver (phase 1) takes ``spec.phase1_options`` and the warm one
    (phase 2) the settings they replace: both phases of a sequence use one pair."""
    from locoman.workers.validate import validate

    tr, b = problem.transcription, problem.bounds
    lbx, ubx = b.lbx.copy(), b.ubx.copy()
    if not free:
        lbx[tr.tcol()] = ubx[tr.tcol()] = np.clip(x0[tr.tcol()], b.lbx[tr.tcol()], b.ubx[tr.tcol()])
    # rows with both bounds infinite stay out of the NLP IPOPT sees (solver_cache.py)
    rows = np.flatnonzero(np.isfinite(b.lbg) | np.isfinite(b.ubg))
    lbg, ubg = b.lbg[rows], b.ubg[rows]
    # the scenario's settings per solve: one transcription serves every scenario of its
    # structure, whatever their tolerance or iteration cap
    options = {**ipopt_options(problem.scenario), **spec.options, **tr.nlp["overrides"]}
    warm_options = dict(spec.warm_options)
    if early:
        warm_options = {**{k: options[k] for k in spec.phase1_options}, **warm_options}
        options = {**options, **spec.phase1_options}
    cold, warm_solver, stall = tr.solvers(rows, options, warm_options)
    # phase 1 (cold) has the opening budget and the early stop (stall.early_fires); phase
    # 2 starts from phase 1's converged point, and its violation may plateau at 0.1–0.3
    cold_start = lam is None
    stall.reset(lbg, ubg, spec.opening if cold_start else None, early=cold_start)
    t0 = time.perf_counter()
    solver, warm = (
        (cold, {}) if lam is None else (warm_solver, {"lam_g0": lam[0][rows], "lam_x0": lam[1]})
    )
    sol = solver(x0=np.clip(x0, lbx, ubx), p=b.p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg, **warm)
    solve_s = time.perf_counter() - t0
    stats = solver.stats()
    iters = int(stats.get("iter_count", -1))
    status = str(stats.get("return_status", "unknown"))
    if stall.stalled_at is not None:
        status = stall.stop_status  # IPOPT says User_Requested_Stop
    x, g = np.array(sol["x"]).ravel(), np.array(sol["g"]).ravel()
    lam_g = np.zeros(tr.ng)
    lam_g[rows] = np.array(sol["lam_g"]).ravel()
    j_res = float(
        max(
            row_violation(g, lbg, ubg),
            np.max(lbx - x, initial=0.0),
            np.max(x - ubx, initial=0.0),
        )
    )
    traj = None
    valid, residuals, failures = False, {}, []
    if np.all(np.isfinite(x)):
        traj = export(problem, x)
        report = validate(traj, problem.scenario)
        valid, residuals, failures = report.valid, report.residuals, list(report.failures)
    ok = bool(stats.get("success", False)) or status in nlp_solvers.SUCCESS
    T = x[tr.tcol()]
    timings = dict(tr.timings, problem_build_s=problem.build_s, warm_start=problem.warm_source)
    # |g − [lbg, ubg]|∞ of every iterate (iterate 0 included), ``results.HISTORY_KEYS``
    timings["violation"] = encode_history(stall.history)
    return TrajectoryResult(
        validated=ok and valid,
        valid=valid,
        j_res=j_res,
        j_jerk=jerk(traj) if traj is not None else float("inf"),
        durations=[float(t) for t in T],
        trajectory=traj,
        solve_time_s=solve_s,
        iterations=iters,
        status=status,
        residuals=residuals,
        failures=failures,
        timings=timings,
        solver=spec.name,
        x=x,
        lam=(lam_g, np.array(sol["lam_x"]).ravel()),
    )


def solve_sequence(
    scenario: Scenario, prefix: Prefix, configurations=None, free_durations: bool = True, **kw
) -> TrajectoryResult:
    """``build`` + ``solve``; without configurations (and without a ``guess``), solve
    problem (8) for them first."""
    if configurations is None and kw.get("guess") is None:
        from locoman.workers.kinematic import solve_prefix

        configurations = solve_prefix(scenario, prefix).configurations
    return solve(build(scenario, prefix, configurations, **kw), free_durations=free_durations)
