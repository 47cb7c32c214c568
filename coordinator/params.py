"""Validation at the door: every run and coordinator parameter, before anything is written.

``submit``/``run`` call ``run_params`` (and the coordinator calls ``check_run_row`` on
every run it picks up, so a row written by an older version or by hand fails alone,
with its reason, instead of crashing the coordinator). Every error is a one-line
``LocomanError`` that names the option and the valid range.

Ranges: ``seed`` 0 .. 2**63 − 1 (numpy's ``SeedSequence`` behind PCG64 accepts any
non-negative integer; the store keeps it in a signed 64-bit INTEGER column, so that is
the range both accept exactly); ``iterations`` 1 .. 10**7; ``depth`` 1 .. 32; β finite
and ≥ 0; leases (``--lease-kin``, ``--lease-to``, ``--lease-sim``) 0 < s ≤ 7 days;
``--max-attempts`` 1 .. 100; ``--db-lease`` 1 .. 3600 s. The robot model's
``locked_joints`` must be joints of the G1 URDF.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from locoman.common.errors import ParameterError, ScenarioError
from locoman.common.robot.urdf import check_locked_joints
from locoman.common.scenario import Scenario
from locoman.common.scenario_files import load_scenario, parse_scenario, resolve
from locoman.common.search_rules import with_search
from locoman.coordinator.store.lease import STALE_AFTER_RANGE

if TYPE_CHECKING:
    from locoman.common.door import DoorReport

SEED_RANGE = (0, 2**63 - 1)
ITERATIONS_RANGE = (1, 10**7)
DEPTH_RANGE = (1, 32)
LEASE_RANGE_S = (0.0, 7 * 24 * 3600.0)
MAX_ATTEMPTS_RANGE = (1, 100)
COUNT_RANGE = (1, 100_000)


def _int_in(name: str, value: object, bounds: tuple[int, int]) -> int:
    low, high = bounds
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise ParameterError(f"{name} must be an integer in {low}..{high}, got {value!r}")
    return value


def _seconds(name: str, value: object, bounds: tuple[float, float], open_low: bool) -> float:
    low, high = bounds
    ok = isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
    ok = ok and (value > low if open_low else value >= low) and value <= high
    if not ok:
        rel = ">" if open_low else "≥"
        raise ParameterError(f"{name} must be {rel} {low:g} and ≤ {high:g} seconds, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class RunParams:
    """A run that may be written: the scenario and its effective search parameters."""

    scenario: Scenario
    iterations: int
    depth: int
    beta: float
    seed: int
    #: the door's warnings (``common.door``): e.g. a goal a lift cannot reach
    warnings: tuple[str, ...] = ()


def check_scenario(scenario: Scenario) -> DoorReport:
    """What a run needs of its scenario beyond the file's own schema: a ``[search]``
    table, known locked joints and a scene that passes the door (``common.door``)."""
    if scenario.search is None:
        raise ScenarioError(f"{scenario.source}: a run needs a [search] table")
    check_locked_joints(scenario)
    from locoman.common import door  # pinocchio and coal: not for every command's start-up

    return door.check_scenario(scenario)


def check_search(iterations: object, depth: object, seed: object, beta: object) -> None:
    _int_in("--iterations", iterations, ITERATIONS_RANGE)
    _int_in("--depth", depth, DEPTH_RANGE)
    check_seed(seed)
    if not isinstance(beta, int | float) or not math.isfinite(beta) or beta < 0:
        raise ParameterError(f"beta must be a finite number ≥ 0, got {beta!r}")


def run_params(
    scenario: str | Path,
    iterations: int | None = None,
    depth: int | None = None,
    seed: int | None = None,
    beta: float | None = None,
    **rules: str | bool | None,
) -> RunParams:
    """Load and check everything a run needs; defaults come from the scenario's ``[search]``.
    ``rules`` (``order``, ``expansion``, ``goal_only_at_limit``: ``--order``,
    ``--expansion``, ``--goal-only-at-limit``; None keeps the file's) rewrite those
    ``[search]`` lines of the run's scenario text (``common.scenario_files.with_search``),
    so the run row records the rules it ran with."""
    if all(v is None for v in rules.values()):
        sc = load_scenario(scenario)
    else:
        path = resolve(scenario)
        text = with_search(path.read_text(encoding="utf-8"), str(path), **rules)
        sc = parse_scenario(text, source=str(path))
    report = check_scenario(sc)
    params = RunParams(
        scenario=sc,
        iterations=sc.search.iterations if iterations is None else iterations,
        depth=sc.search.depth if depth is None else depth,
        beta=sc.search.beta if beta is None else beta,
        seed=sc.search.seed if seed is None else seed,
        warnings=tuple(f.message for f in report.warnings),
    )
    check_search(params.iterations, params.depth, params.seed, params.beta)
    return params


def check_seed(value: object) -> int:
    """A seed of a numpy ``Generator`` the store can keep: 0 .. 2**63 − 1."""
    return _int_in("--seed", value, SEED_RANGE)


def check_count(name: str, value: object) -> int:
    """A count of items to sample (``--false-negatives``): 1 .. 10**5."""
    return _int_in(name, value, COUNT_RANGE)


def check_run_row(run: dict) -> Scenario:
    """A ``runs`` row the coordinator is about to start or resume: the same checks."""
    sc = parse_scenario(run["scenario_text"], source=f"run {run['id']}")
    check_scenario(sc)
    check_search(run["iterations"], run["depth"], run["seed"], run["beta"])
    return sc


def coordinator_params(
    lease_kin: float,
    lease_to: float,
    max_attempts: int,
    db_lease: float,
    lease_sim: float = 300.0,
) -> dict[str, float]:
    """Check the coordinator's options; returns the job lease per kind."""
    _int_in("--max-attempts", max_attempts, MAX_ATTEMPTS_RANGE)
    _seconds("--db-lease", db_lease, STALE_AFTER_RANGE, open_low=False)
    return {
        "kin": _seconds("--lease-kin", lease_kin, LEASE_RANGE_S, open_low=True),
        "to": _seconds("--lease-to", lease_to, LEASE_RANGE_S, open_low=True),
        "sim": _seconds("--lease-sim", lease_sim, LEASE_RANGE_S, open_low=True),
    }
