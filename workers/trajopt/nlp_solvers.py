"""The NLP solvers of problem (10), selected by ``[solver.trajopt] nlp_solver``.

Both are IPOPT + MUMPS on the same transcription (``transcription.py``), handed only
the rows the sequence bounds (``Transcription.solvers``), in the same two-phase scheme
(``solve.py``); they differ in how IPOPT's barrier parameter μ moves:

* ``"adaptive"`` (the default): the adaptive μ rule (quality-function oracle) without
  its monotone safeguard (``adaptive_mu_globalization = never-monotone-mode``). From the
  interpolated warm start phase 1 then takes 37 (throw) to 57 (lift) iterations instead
  of 134–238: the monotone rule spent ~40 iterations at μ = 10⁻³ alternating a step of
  α ≈ 10⁻⁴ with a restoration step, and the adaptive rule with its safeguard fell back
  to that mode (measured 2026-12-17, docs/trajopt.md "NLP solvers"). Phase 1 stops at
  its first nearly optimal feasible iterate (``PHASE1_EARLY``; the lift's 57 → 22).
* ``"ipopt"``: the monotone μ rule from μ₀ = 10⁻³ (``ipopt_options.ipopt_options``), the
  reference and the fallback.

The adaptive rule is fast when it works and can wander off when it does not (one
grasp-then-throw climbed to μ = 10^4.3), so ``"adaptive"`` has an *opening* budget: a
phase 1 that does not halve its constraint violation every 25 iterates until it is
within 1, or is not within 1 by iteration ``OPENING``, stops as ``stall.SLOW_OPENING``.
An ``"adaptive"`` solve that ends without a verdict (``VERDICTS``: converged, IPOPT's
local infeasibility, ``stall.STATUS`` or ``stall.STALLED_EARLY``: a sequence whose
violation stopped falling far from feasibility is not solved again) — a slow
opening, the iteration cap, a failed restoration, an error in the step computation, a
NaN — is solved again by ``fallback``; its result then says ``solver = "ipopt"`` and
``timings["fallback_*"]`` keeps the first attempt.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from locoman.common.errors import ScenarioError
from locoman.common.scenario import TRAJOPT_NLP_SOLVERS
from locoman.workers.trajopt.stall import STALLED_EARLY
from locoman.workers.trajopt.stall import STATUS as STALLED

SUCCESS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
#: statuses that are a verdict on the sequence (no fallback after them)
VERDICTS = (*SUCCESS, "Infeasible_Problem_Detected", STALLED, STALLED_EARLY)


@dataclass(frozen=True)
class NlpSolver:
    """One way to solve the transcription: IPOPT options, opening budget and fallback."""

    name: str
    options: dict = field(default_factory=dict)  # over ipopt_options.ipopt_options, both phases
    warm_options: dict = field(default_factory=dict)  # over ipopt_options.WARM_START
    #: over ``options`` in phase 1 when a phase 2 follows (phase 2 keeps ``options``)
    phase1_options: dict = field(default_factory=dict)
    fallback: str | None = None  # solver of a solve that ended without a verdict
    opening: int | None = None  # phase 1's budget to reach violation 1 (stall.py) [iterations]


ADAPTIVE_MU = {
    "ipopt.mu_strategy": "adaptive",
    "ipopt.adaptive_mu_globalization": "never-monotone-mode",
}

#: phase 2 starts from phase 1's x only: IPOPT initialises the multipliers itself (from
#: phase 1's λ the throw's phase 2 took 79 iterations, cold 45; lift 64 → 66,
#: grasp-and-lift 63 → 72; 2026-12-17)
ADAPTIVE_WARM = {"ipopt.warm_start_init_point": "no"}
#: phase 1 is only phase 2's starting point: stop it at the first feasible iterate
#: (J_res ≤ CONSTR_VIOL_TOL) whose scaled optimality error is within 0.1 and
#: complementarity within 1e-2, not at tol. Lift 57 + 66 → 22 + 56 iterations (15.4 →
#: 9.4 s), throw and grasp-and-lift unchanged (37 + 45, 24 + 72: neither meets it before
#: converging); an optimality error of 1, or complementarity 0.1, cost the throw's phase 2
#: 45 → 109 iterations, and phase 1's multipliers in phase 2 moved it to 79 (2026-12-17)
PHASE1_EARLY = {"ipopt.acceptable_tol": 1e-1, "ipopt.acceptable_compl_inf_tol": 1e-2}
#: the adaptive rule's phase 1 reached violation ≤ 1 by iteration 19 (lift), 21 (grasp-
#: and-lift) and 35 (throw); one that has not by 60 goes to the fallback (``stall.py``)
OPENING = 60

NLP_SOLVERS = {
    "adaptive": NlpSolver(
        "adaptive", ADAPTIVE_MU, ADAPTIVE_WARM, PHASE1_EARLY, fallback="ipopt", opening=OPENING
    ),
    "ipopt": NlpSolver("ipopt"),
}
assert tuple(NLP_SOLVERS) == TRAJOPT_NLP_SOLVERS


def nlp_solver(name: str) -> NlpSolver:
    """The solver called ``name``; an unknown name is refused with the valid ones."""
    if name not in NLP_SOLVERS:
        raise ScenarioError(
            f"unknown trajopt nlp_solver {name!r}; valid: " + ", ".join(NLP_SOLVERS)
        )
    return NLP_SOLVERS[name]


def with_nlp_solver(scenario, name: str):
    """``scenario`` with ``[solver.trajopt] nlp_solver = name`` (checked)."""
    nlp_solver(name)
    return dataclasses.replace(
        scenario, trajopt=dataclasses.replace(scenario.trajopt, nlp_solver=name)
    )


def needs_fallback(status: str) -> bool:
    """True when a solve ended with ``status`` without a verdict on its sequence."""
    return status not in VERDICTS
