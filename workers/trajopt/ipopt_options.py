"""IPOPT options of problem (10): the NLP's own, a scenario's and the warm start's.

``NLP_OPTIONS`` go with every transcription (derivatives supplied, MUMPS, quiet);
``ipopt_options(scenario)`` are applied per solve (one transcription serves every
scenario of its structure, whatever their tolerance or iteration cap); ``WARM_START``
are those of a solve that starts from a previous solution and its multipliers
(phase 2). ``nlp_solvers`` layers each NLP solver's own options on top. The
measurements behind the tuned values are in docs/trajopt.md.
"""

from __future__ import annotations

import os

from locoman.common.scenario import Scenario

#: IPOPT's acceptable (scaled) optimality error: a feasible point this close is returned.
ACCEPTABLE_TOL = 1e-2
#: IPOPT's (unscaled) constraint-violation tolerance; J_res must end below 1e-6.
CONSTR_VIOL_TOL = 1e-6

#: nlpsol options of every transcription (the derivative functions are added per build)
NLP_OPTIONS = {
    "calc_lam_p": False,
    "calc_lam_x": False,
    "no_nlp_grad": True,
    "print_time": False,
    "error_on_fail": False,
    "ipopt.linear_solver": "mumps",
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",
    "ipopt.fixed_variable_treatment": "make_parameter",
}

#: IPOPT options of a solve that starts from a previous solution and its multipliers.
WARM_START = {
    "ipopt.warm_start_init_point": "yes",
    # from phase 1's solution the barrier is near its end already: μ₀ = 1e-4 instead of
    # 1e-5 took the lift's phase 2 from 79 to 47 iterations, the throw's from 117 to 58
    "ipopt.mu_init": 1e-4,
    "ipopt.warm_start_bound_push": 1e-6,
    "ipopt.warm_start_slack_bound_push": 1e-6,
    "ipopt.warm_start_mult_bound_push": 1e-6,
    # no MC64 permutation/scaling before MUMPS' LDLᵀ: with the durations free, the
    # automatic choice made some factorisations ~5× slower (the lift's phase 2 27-30 s
    # → 10 s at the same 54 iterations)
    "ipopt.mumps_permuting_scaling": 0,
}


def ipopt_options(scenario: Scenario) -> dict:
    """The scenario's IPOPT options (``[solver.trajopt]``) and the solve strategy's."""
    ts = scenario.trajopt
    return {
        "ipopt.tol": ts.tolerance,
        # unscaled; the validator's tolerances are ~1e-6 (integration) to 1e-4 m
        "ipopt.constr_viol_tol": CONSTR_VIOL_TOL,
        # a feasible point (to CONSTR_VIOL_TOL) whose scaled optimality error stays within
        # ACCEPTABLE_TOL at one iteration is returned as Solved_To_Acceptable_Level
        "ipopt.acceptable_tol": ACCEPTABLE_TOL,
        "ipopt.acceptable_iter": 1,
        "ipopt.acceptable_constr_viol_tol": CONSTR_VIOL_TOL,
        "ipopt.acceptable_compl_inf_tol": 1e-3,
        "ipopt.max_iter": ts.max_iterations,
        "ipopt.mu_strategy": "monotone",
        # the warm start is near the manifold in most rows: starting the barrier at 1e-3
        # instead of 0.1 took the throw from 319 + 123 to 220 + 68 iterations
        # (1e-4 and adaptive μ were slower)
        "ipopt.mu_init": 1e-3,
        # start the constraint multipliers at 0 instead of IPOPT's least-squares estimate:
        # from a warm start far from the manifold the estimate is large and makes the
        # Lagrangian's Hessian indefinite (inertia correction up to 10^1.7 and steps of
        # 1 %); the throw's phase 1 took 218 instead of 312 iterations
        "ipopt.constr_mult_init_max": 0.0,
        # IPOPT relaxes every bound by 1e-8 (bound_relax_factor) while it iterates; project
        # the returned point back, so that T_k ≥ T_min etc. hold exactly in the file (the
        # iterates are not affected)
        "ipopt.honor_original_bounds": "yes",
        "ipopt.print_level": int(os.environ.get("LOCOMAN_IPOPT_PRINT", "0")),
        **(
            {"ipopt.print_timing_statistics": "yes", "ipopt.max_iter": 20}
            if os.environ.get("LOCOMAN_IPOPT_TIMING")
            else {}
        ),
    }
