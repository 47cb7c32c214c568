"""Read-side reports over the search tree: run progress, solution lists, read-only SQL,
the coordinator holding the database and its workers.

What ``locoman status``, ``locoman solutions`` (``--families``), ``locoman workers``,
``locoman query`` and ``locoman report`` print, and the trajectories ``locoman
export``/``show``/``plot`` read. The queries are ``coordinator.store.reads``; this
module puts them together for the CLI and the viewer.
"""

from __future__ import annotations

import functools

import numpy as np
from sqlalchemy import Connection

from locoman.common.errors import LocomanError, StoreError
from locoman.common.modes import sequence_label
from locoman.common.results import fake_banner
from locoman.common.scenario import Scenario
from locoman.common.scenario_files import parse_scenario
from locoman.common.search_rules import rules_summary
from locoman.common.trajectory import Trajectory
from locoman.coordinator.store import get_run, get_solution
from locoman.coordinator.store import reads as _reads
from locoman.coordinator.store.codec import decode_arrays
from locoman.coordinator.store.query import readonly_query
from locoman.coordinator.store.reads import (
    EXECUTED,
    NOT_SIMULATED,
    SIM_ERROR,
    SIM_PENDING,
    UNLABELLED,
    coordinator_status,
    failed_to_jobs,
    family_counts,
    progress,
    sim_verdicts,
    solve_times,
    tree_by_depth,
    worker_list,
)

__all__ = [
    "EXECUTED",
    "fake_banner",
    "NOT_SIMULATED",
    "SIM_ERROR",
    "SIM_PENDING",
    "UNLABELLED",
    "coordinator_status",
    "failed_to_jobs",
    "families",
    "family_counts",
    "list_solutions",
    "pick_solutions",
    "progress",
    "readonly_query",
    "run_scenario",
    "rules_summary",
    "run_report",
    "sim_verdicts",
    "solution_trajectory",
    "solve_times",
    "tree_by_depth",
    "worker_list",
]


@functools.lru_cache(maxsize=16)
def _run_scenario(text: str) -> Scenario | None:
    try:
        return parse_scenario(text, source="<run scenario>")
    except LocomanError:
        return None


def run_scenario(conn: Connection, run_id: int) -> Scenario | None:
    """The scenario a run recorded, parsed (None if its text no longer parses)."""
    return _run_scenario(get_run(conn, run_id)["scenario_text"])


def list_solutions(conn: Connection, run_id: int) -> list[dict]:
    """``coordinator.store.reads.list_solutions``, each with its ``sequence`` in short
    form (``common.modes.sequence_label``: ``c1 left_hand→box_left · c2 …``)."""
    rows = _reads.list_solutions(conn, run_id)
    scenario = run_scenario(conn, run_id)
    for s in rows:
        s["sequence"] = sequence_label(s["modes"], scenario)
    return rows


def pick_solutions(
    rows: list[dict], validated: bool = False, failed: bool = False, limit: int | None = None
) -> list[dict]:
    """The rows ``solutions --validated/--failed --limit N`` lists: only the validated
    ones, only the failed ones (both flags or neither: all), the first ``limit`` of them."""
    if validated != failed:
        rows = [s for s in rows if s["validated"] == validated]
    return rows if limit is None else rows[:limit]


def families(conn: Connection, run_id: int, solutions: list[dict] | None = None) -> list[dict]:
    """Per behaviour family of the run's validated solutions: ``family``, ``count``,
    ``best`` (the id of its lowest-J solution, the one to play), ``simulated`` (rolled out
    in MuJoCo) and ``executed`` (of those, executed), most solutions first. ``solutions``:
    the run's ``list_solutions`` when the caller has read it already."""
    best: dict[str, int] = {}
    simulated: dict[str, int] = {}
    executed: dict[str, int] = {}
    if solutions is None:
        solutions = _reads.list_solutions(conn, run_id)
    for sol in solutions:  # validated first, best J first
        if sol["validated"]:
            name = sol["family"] or UNLABELLED
            best.setdefault(name, sol["id"])
            if sol["executed"] is not None:
                simulated[name] = simulated.get(name, 0) + 1
                executed[name] = executed.get(name, 0) + sol["executed"]
    return [
        {
            "family": name,
            "count": n,
            "best": best[name],
            "simulated": simulated.get(name, 0),
            "executed": executed.get(name, 0),
        }
        for name, n in family_counts(conn, run_id).items()
    ]


def solution_trajectory(conn: Connection, solution_id: int) -> Trajectory:
    """A solution's trajectory (rows without the scenario text get the run's)."""
    sol = get_solution(conn, solution_id)
    if sol["trajectory"] is None:
        raise StoreError(f"solution {solution_id} has no trajectory (status {sol['status']})")
    arrays = decode_arrays(sol["trajectory"])
    arrays.setdefault("scenario", np.array(get_run(conn, sol["run_id"])["scenario_text"]))
    return Trajectory.from_arrays(arrays)  # checks the .npz contract on the way out


def run_report(conn: Connection, run_id: int) -> dict:
    """Everything ``locoman report`` shows about a run, as plain data."""
    return {
        "progress": progress(conn, run_id),
        "scenario_text": get_run(conn, run_id)["scenario_text"],
        "depths": tree_by_depth(conn, run_id),
        "solve_times": solve_times(conn, run_id),
        "solutions": list_solutions(conn, run_id),
        "families": families(conn, run_id),
    }
