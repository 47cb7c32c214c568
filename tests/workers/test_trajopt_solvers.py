"""``[solver.trajopt] nlp_solver``: the choice is validated, and a solve without a verdict
falls back to the reference solver, which says so."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from locoman.common.errors import ScenarioError
from locoman.common.messages import ToResult, decode
from locoman.common.modes import Prefix
from locoman.common.scenario import TRAJOPT_NLP_SOLVERS
from locoman.common.scenario_files import load_scenario
from locoman.workers.trajopt import nlp_solvers
from locoman.workers.trajopt.stall import SLOW_OPENING, STALLED_EARLY
from locoman.workers.trajopt.stall import STATUS as STALLED
from tests.common.test_modes import LIFT


def test_nlp_solver_names_match_the_scenario_choices():
    """The scenario's choices are the solvers ``nlp_solvers`` has; another name is refused
    in one line naming them."""
    assert tuple(nlp_solvers.NLP_SOLVERS) == TRAJOPT_NLP_SOLVERS
    with pytest.raises(ScenarioError, match="valid: adaptive, ipopt"):
        nlp_solvers.nlp_solver("sqp")


def test_cli_refuses_an_unknown_nlp_solver_in_one_line():
    """``locoman trajopt --nlp-solver fatrop`` exits 2 with one line naming the choices."""
    from typer.testing import CliRunner

    from locoman.coordinator.cli import app

    out = CliRunner().invoke(
        app, ["trajopt", "scenario1", "--sequence", ";".join(LIFT), "--nlp-solver", "fatrop"]
    )
    assert out.exit_code == 2
    assert "valid: adaptive, ipopt" in out.output and out.output.count("\n") == 1


def test_only_solves_without_a_verdict_fall_back():
    """Converged, locally infeasible and stalled (late or early) solves are verdicts; the
    iteration cap, a failed restoration and a slow opening are not."""
    for status in ("Solve_Succeeded", "Solved_To_Acceptable_Level"):
        assert not nlp_solvers.needs_fallback(status)
    assert not nlp_solvers.needs_fallback("Infeasible_Problem_Detected")
    assert not nlp_solvers.needs_fallback(STALLED)
    assert not nlp_solvers.needs_fallback(STALLED_EARLY)
    for status in ("Maximum_Iterations_Exceeded", "Restoration_Failed", SLOW_OPENING):
        assert nlp_solvers.needs_fallback(status)
    assert nlp_solvers.NLP_SOLVERS["ipopt"].fallback is None


def test_capped_adaptive_solve_is_solved_again_by_ipopt():
    """An ``adaptive`` solve stopped by a 3-iteration cap (the scenario's, although the
    process's transcription may have been built for a 400 cap) is re-solved by ``ipopt``:
    the result names ``ipopt``, keeps the first attempt in ``timings["fallback_*"]``,
    counts both attempts' iterations; both saw only the bounded rows."""
    from locoman.workers.kinematic import solve_prefix
    from locoman.workers.trajopt import build, solve

    sc = load_scenario("scenario1")
    sc = dataclasses.replace(sc, trajopt=dataclasses.replace(sc.trajopt, max_iterations=3))
    prefix = Prefix.parse(";".join([LIFT[0], LIFT[2], LIFT[3]]), sc)
    problem = build(sc, prefix, solve_prefix(sc, prefix).configurations)
    r = solve(problem)
    assert r.solver == "ipopt" and not r.validated
    fb = r.phases()["fallback"]
    assert fb["solver"] == "adaptive" and fb["status"] == "Maximum_Iterations_Exceeded"
    assert fb["iterations"] == 3 and r.iterations == 6 and fb["s"] < r.solve_time_s
    # the result travels to the coordinator as it is (timings are flat scalars on the wire)
    back = decode(ToResult(job_id=1, attempt=1, worker="w", result=r).encode()).result
    assert back.solver == "ipopt" and back.phases()["fallback"] == fb
    # both attempts' violation histories: iterate 0 and three iterations each
    assert {k: len(v) for k, v in back.histories().items()} == {
        "phase1_violation": 4,
        "fallback_phase1_violation": 4,
    }
    assert back.histories() == r.histories()
    assert r.status == "Maximum_Iterations_Exceeded"
    tr = problem.transcription
    sizes = {len(np.frombuffer(key[0], dtype=np.int64)) for key in tr._solvers.keys()}
    bounded = np.isfinite(problem.bounds.lbg) | np.isfinite(problem.bounds.ubg)
    assert sizes == {int(bounded.sum())} and int(bounded.sum()) < tr.ng
    direct = solve(problem, nlp_solver="ipopt")
    assert direct.solver == "ipopt" and direct.phases()["fallback"] is None


@pytest.mark.slow
def test_phase_1_stops_early_only_when_phase_2_follows(monkeypatch):
    """``adaptive``'s phase 1 takes ``PHASE1_EARLY`` only when phase 2 follows, phase 2 gets
    the scenario's acceptable settings back (one solver pair serves both phases), and a
    phase-1-only solve keeps the scenario's; both solves validate."""
    from locoman.workers.kinematic import solve_prefix
    from locoman.workers.trajopt import build, solve
    from locoman.workers.trajopt.solve import ipopt_options
    from locoman.workers.trajopt.transcription import Transcription

    # the grasp-lift-place: the adaptive rule converges on it with margin (its iterates'
    # pace within 1.7x of the first ones'); on the direct lift its multipliers diverge
    # and the fallback solves it (a slow-iterations stop)
    sc = load_scenario("scenario1")
    prefix = Prefix.parse(";".join(LIFT), sc)
    problem = build(sc, prefix, solve_prefix(sc, prefix).configurations)
    calls, real = [], Transcription.solvers

    def spy(self, rows, options=None, warm_options=None):
        calls.append((dict(options), dict(warm_options)))
        return real(self, rows, options, warm_options)

    monkeypatch.setattr(Transcription, "solvers", spy)
    both = solve(problem)
    assert both.validated and both.timings["phase"] == 2 and both.phases()["phase1_status"]
    assert len(calls) == 2 and calls[0] == calls[1]
    options, warm = calls[0]
    keys = nlp_solvers.PHASE1_EARLY
    assert {k: options[k] for k in keys} == keys
    scenario_values = {k: ipopt_options(sc)[k] for k in keys}
    assert scenario_values != keys
    assert {k: warm[k] for k in keys} == scenario_values
    calls.clear()
    only = solve(problem, free_durations=False)
    assert only.validated and "phase" not in only.timings and len(calls) == 1
    assert {k: calls[0][0][k] for k in keys} == scenario_values
