"""The result of each solver, from the solve to the database row.

``KinematicResult`` (problem 8), ``TrajectoryResult`` (problem 10) and
``SimulationResult`` (a validated plan rolled out in MuJoCo) are what the workers
return, the body of the ``KinResult``/``ToResult``/``SimResult`` wire messages (their
wire schema is derived from these fields, ``common.wire.schema``) and what the
coordinator's recorder writes: the ``nodes``, ``solutions`` and ``simulations`` columns
carry these field names. Fields declared ``local()`` (solver internals) stay in the
worker.

J_TO (eq. 15) is the worker's to compute (``j_to``): J_res + w_jerk·J_jerk for a
validated trajectory with finite costs, else ``INFEASIBLE_COST``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from locoman.common import wire
from locoman.common.errors import DecodeError, TrajectoryError
from locoman.common.trajectory import Trajectory

INFEASIBLE_COST = 1.0
"""J of a prefix that makes no progress: J_kin is scaled to O(1), so 1.0 reads as 'none'."""

Config = tuple[np.ndarray, np.ndarray]
Configurations = tuple[Config, ...]
"""[(q_i (nq,), object_pose_i (7,)), ...] of problem (8), one pair per mode, q_0 first."""


def check_trajectory(v, where: str) -> Trajectory:
    """A trajectory on the wire: the file contract's arrays, checked by ``Trajectory``."""
    arrays = wire.check_arrays(v, where)
    try:
        return Trajectory.from_arrays(arrays)
    except TrajectoryError as exc:
        raise DecodeError(f"{where}: {exc}") from None


@wire.wire_equality
@dataclass(eq=False)
class KinematicResult:
    """Outcome of problem (8) for one prefix.

    ``configurations``: (q [nq], object pose [7]) per mode, q_0 first. ``j_kin``: eq. (14),
    the distance [m] of the box at q_d to X_goal divided by that distance at q_0
    (1 = no progress, 0 = in X_goal). ``reason`` says why a prefix is infeasible.
    ``solver``: the NLP solver that produced it.
    """

    feasible: bool
    j_kin: float
    configurations: Configurations = wire.wired(wire.check_configs)
    solve_time_s: float = 0.0
    iterations: int = 0
    status: str = ""
    max_violation: float = 0.0
    reason: str | None = None
    attempts: int = 1
    warm: bool = False
    residuals: dict[str, float] = wire.wired(wire.check_str_floats, default_factory=dict)
    solver: str = "ipopt"

    def to_dict(self) -> dict:
        """The JSON form of ``locoman kin --json``."""
        return {
            "feasible": self.feasible,
            "j_kin": self.j_kin,
            "solve_time_s": self.solve_time_s,
            "iterations": self.iterations,
            "status": self.status,
            "max_violation": self.max_violation,
            "reason": self.reason,
            "attempts": self.attempts,
            "warm": self.warm,
            "residuals": self.residuals,
            "solver": self.solver,
            "configurations": [
                {"q": np.asarray(q).tolist(), "object_pose": np.asarray(o).tolist()}
                for q, o in self.configurations
            ],
        }


#: ``timings`` keys of problem (10)'s two-phase solve (``workers.trajopt.solve``).
PHASE_KEYS = (
    "phase",
    "phase1_iterations",
    "phase1_s",
    "phase1_status",
    "phase2_iterations",
    "phase2_s",
    "phase2_status",
)
#: ``timings`` keys of a result produced by a fallback solver: the first attempt's
#: solver, status, iterations and solver time [s] (``phases()["fallback"]``).
FALLBACK_KEYS = ("solver", "status", "iterations", "s")
#: ``timings`` keys of the per-iterate constraint violation |g − [lbg, ubg]|∞ of each
#: phase (``fallback_phase1_violation``: the first attempt's phase 1), as
#: ``encode_history`` strings (``timings`` holds scalars only: it travels as one map)
HISTORY_KEYS = ("phase1_violation", "phase2_violation", "fallback_phase1_violation")


def encode_history(values: Iterable[float]) -> str:
    """Floats -> one string of 3-significant-digit numbers separated by spaces
    (~6 characters an iterate: a 400-iteration phase is ~2.5 kB)."""
    return " ".join(f"{float(v):.3g}" for v in values)


def decode_history(text: str) -> list[float]:
    """Inverse of ``encode_history`` (``inf``/``nan`` included)."""
    return [float(v) for v in text.split()]


@wire.wire_equality
@dataclass(eq=False)
class TrajectoryResult:
    """Outcome of problem (10) for one sequence.

    ``validated`` = the solver succeeded AND ``workers.validate`` accepted the exported
    trajectory (``valid``: the validator's verdict alone). J_res: the largest constraint
    violation at the end of the solve; J_jerk: eq. (15)'s jerk term; ``j_to``: J_TO of
    eq. (15), set by the worker (``with_j_to``). ``x``/``lam``: the solver's last primal
    and dual point, kept in the worker for warm starts.
    """

    validated: bool
    valid: bool
    j_res: float
    j_jerk: float
    durations: list[float] = wire.wired(wire.check_floats)
    trajectory: Trajectory | None = wire.wired(
        wire.optional(check_trajectory), encode=Trajectory.to_arrays
    )
    solve_time_s: float = 0.0
    iterations: int = 0
    status: str = ""
    residuals: dict = wire.wired(wire.check_str_floats, default_factory=dict)
    failures: list[str] = wire.wired(wire.check_strs, default_factory=list)
    timings: dict = wire.wired(wire.check_scalars, default_factory=dict)
    x: np.ndarray | None = wire.local(default=None)
    lam: tuple | None = wire.local(default=None)  # (λ_g, λ_x) at x
    j_to: float | None = None
    solver: str = "ipopt"

    @property
    def converged(self) -> bool:
        """The older name of ``validated``."""
        return self.validated

    @converged.setter
    def converged(self, value: bool) -> None:
        self.validated = value

    def phases(self) -> dict:
        """The two-phase solve's figures from ``timings`` (``PHASE_KEYS``; None if absent):
        whose solution it is (1 or 2), iterations and solver time [s] per phase, phase
        2's status, and ``fallback`` (the first solver's name, status, iterations and time
        [s] when the result is its fallback's, else None)."""
        out = {k: self.timings.get(k) for k in PHASE_KEYS}
        fb = {k: self.timings.get(f"fallback_{k}") for k in FALLBACK_KEYS}
        out["fallback"] = fb if fb["solver"] is not None else None
        return out

    def histories(self) -> dict[str, list[float]]:
        """The per-iterate violation [m, rad, N, N·m] of each phase that recorded one
        (``HISTORY_KEYS`` present in ``timings``), decoded."""
        return {k: decode_history(self.timings[k]) for k in HISTORY_KEYS if k in self.timings}

    def with_j_to(self, w_jerk: float) -> TrajectoryResult:
        """Set ``j_to`` by eq. (15) (the penalty unless validated with finite costs)."""
        self.j_to = j_to(self.validated, self.j_res, self.j_jerk, w_jerk)
        return self

    def to_dict(self) -> dict:
        """JSON-ready summary (the CLI's ``--json`` keys, plus timings and failures)."""
        return {
            "validated": self.validated,
            "converged": self.validated,
            "valid": self.valid,
            "j_res": self.j_res,
            "j_jerk": self.j_jerk,
            "j_to": self.j_to,
            "durations": list(self.durations),
            "solve_time_s": self.solve_time_s,
            "iterations": self.iterations,
            "status": self.status,
            "residuals": self.residuals,
            "failures": list(self.failures),
            "timings": self.timings,
            "solver": self.solver,
        }


@wire.wire_equality
@dataclass(eq=False)
class SimulationResult:
    """Outcome of rolling a validated plan out in MuJoCo (``workers.simulate``).

    ``executed``: every criterion held; ``first_failure``: the criterion whose violation
    began first ("" when executed); ``criteria``: criterion name -> whether it held
    (``workers.simulate.verdict.CRITERIA``); ``figures``: the rollout's figures, name ->
    value in [m], [rad], [s], [m/s] or a ratio (``Figures``); ``wall_time_s``: the
    rollout's wall time [s]; ``engine``: what simulated it (``"mujoco 4.2.0"``);
    ``trajectory``: the simulated motion in the file contract, or None.
    """

    executed: bool
    first_failure: str = ""
    criteria: dict[str, bool] = wire.wired(wire.check_str_bools, default_factory=dict)
    figures: dict[str, float] = wire.wired(wire.check_str_floats, default_factory=dict)
    wall_time_s: float = 0.0
    engine: str = ""
    trajectory: Trajectory | None = wire.wired(
        wire.optional(check_trajectory), encode=Trajectory.to_arrays, default=None
    )

    def to_dict(self) -> dict:
        """JSON-ready summary (without the trajectory)."""
        return {
            "executed": self.executed,
            "first_failure": self.first_failure,
            "criteria": dict(self.criteria),
            "figures": dict(self.figures),
            "wall_time_s": self.wall_time_s,
            "engine": self.engine,
        }


def j_to(validated: bool, j_res: float, j_jerk: float, w_jerk: float) -> float:
    """J_TO of eq. (15): J_res + w_jerk·J_jerk, or ``INFEASIBLE_COST`` if not validated."""
    ok = validated and math.isfinite(j_res) and math.isfinite(j_jerk)
    return j_res + w_jerk * j_jerk if ok else INFEASIBLE_COST


FAKE_SOLVERS = ("instant", "replay")
"""The ``solver`` of the test solvers' results (``workers.fakes``: ``--solver instant`` and
``sleep:S``; ``workers.replay``: ``replay:TRACE``, a recorded run's answers): nothing was
solved, so no view may show them as real."""


FAKE_TITLE = " · FAKE (test solver, nothing solved)"
"""What the title of a page or a playback of a test solver's results ends with."""


def fake_banner(solvers: Iterable[str | None]) -> str | None:
    """The warning every view of fake results carries (None when every solver is real)."""
    fake = sorted({s for s in solvers if s in FAKE_SOLVERS})
    if not fake:
        return None
    return (
        f"FAKE RESULTS: solver {', '.join(fake)} (a test solver: nothing was solved, the "
        "figures are pseudo-random or replayed from a recorded run; tests and benchmarks only)"
    )


def failure_reason(status: str | None, failures: Sequence[str]) -> str:
    """Why a TO result did not validate, in one line: the solver's status and the
    validator's first failed check, ``Stalled_Infeasible; 8 checks fail, first
    integration_q: 0.1182 (tolerance 1e-06) at interval 23``."""
    out = f"solver {status or 'gave no status'}"
    if failures:
        n = len(failures)
        out += f"; {n} check{'s' if n > 1 else ''} fail{'' if n > 1 else 's'}, first {failures[0]}"
    return out
