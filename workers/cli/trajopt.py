"""``locoman trajopt``: solve problem (10) for one contact-mode sequence."""

from __future__ import annotations

from pathlib import Path

import typer

from locoman.common.clitools import emit_json, guarded

JSON_KEYS = (
    "validated",
    "converged",
    "valid",
    "j_res",
    "j_jerk",
    "durations",
    "solve_time_s",
    "iterations",
    "status",
    "residuals",
    "j_to",
    "solver",
    "phases",
)


def register(app: typer.Typer) -> None:
    """Add ``trajopt`` to ``app``."""
    app.command("trajopt")(trajopt)


@guarded
def trajopt(
    scenario: str = typer.Argument(..., help="Scenario name (scenario1) or path to a .toml file."),
    sequence: str = typer.Option(
        ..., "--sequence", "-s", help="Modes c_0;c_1;...;c_K in text form, starting at c_init."
    ),
    out: Path = typer.Option(  # noqa: B008
        None, "--out", "-o", help="Write the trajectory (.npz) here."
    ),
    fixed_durations: bool = typer.Option(
        False, "--fixed-durations", help="Hold every T_k at the warm start's (phase 1 only)."
    ),
    nlp_solver: str = typer.Option(
        None,
        "--nlp-solver",
        help="NLP solver instead of the scenario's [solver.trajopt] nlp_solver: adaptive, ipopt.",
    ),
    guess: Path = typer.Option(  # noqa: B008
        None,
        "--guess",
        help="Warm-start from this solved trajectory (.npz) of a sibling sequence (same "
        "number of modes, e.g. another goal mode) instead of problem (8)'s configurations.",
    ),
    json_: bool = typer.Option(False, "--json", help="Print one JSON object."),
) -> None:
    """Solve the trajectory optimisation, problem (10).

    Solve the full trajectory optimisation (eq. 10) warm-started from problem (8)
    (or from --guess, a sibling's solved trajectory).

    Exit 0 when IPOPT converged and the validator accepts the trajectory, 1 otherwise,
    2 on a bad scenario or sequence.

    \b
    Example: locoman trajopt scenario1 -s "$SEQ" --out plan.npz
    (SEQ: modes c_0;...;c_K, e.g. a goal node's prefix from locoman query)
    """
    from locoman.common.door import load_checked
    from locoman.common.modes import Prefix
    from locoman.workers.scenarios import w_jerk
    from locoman.workers.trajopt import solve_sequence

    sc = load_checked(scenario)
    prefix = Prefix.parse(sequence, sc)
    if nlp_solver is not None:
        from locoman.workers.trajopt.nlp_solvers import with_nlp_solver

        sc = with_nlp_solver(sc, nlp_solver)
    seed = None
    if guess is not None:
        from locoman.common.trajectory import Trajectory

        seed = Trajectory.load(guess)
    result = solve_sequence(sc, prefix, free_durations=not fixed_durations, guess=seed)
    result.with_j_to(w_jerk(sc))
    if out is not None and result.trajectory is not None:
        result.trajectory.save(out)
    if json_:
        d = result.to_dict()
        d["phases"] = result.phases()
        emit_json({k: d[k] for k in JSON_KEYS})
    else:
        verdict = "converged" if result.converged else f"not converged ({result.status})"
        durations = ", ".join(f"{t:.3f}" for t in result.durations)
        typer.echo(
            f"{verdict}: valid {result.valid}, J_res {result.j_res:.2e}, J_jerk "
            f"{result.j_jerk:.3g}, T = [{durations}] s, {result.iterations} iterations, "
            f"{result.solve_time_s:.2f} s"
        )
        for line in result.failures:
            typer.echo(f"  {line}")
    raise typer.Exit(0 if result.converged else 1)
