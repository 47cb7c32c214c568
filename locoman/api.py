"""The Python API: a scene, one contact-mode sequence, a search, and its database.

The functions a notebook needs, each a thin door to the part that does the work (the
command line calls the same parts)::

    import locoman

    scene = locoman.load_scenario("scenario1")              # checked at the door
    result = locoman.solve(scene, SEQUENCE)                 # problems (8) then (10)
    report = locoman.validate(result.trajectory, scene)     # physics, tolerance by rule
    summary = locoman.search("scenario1", iterations=20, db="runs.sqlite")
    with locoman.open_database("runs.sqlite") as db:
        best = db.solutions(summary["run_id"])[0]
        locoman.show(db.trajectory(best.id), "best.html")

A sequence is a list of modes in their text form (``Mode.format``, one per stage, the
first the scene's initial mode), or one string with the modes joined by ``;``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields
from pathlib import Path

from locoman.common.door import DoorReport
from locoman.common.errors import LocomanError
from locoman.common.modes import Prefix
from locoman.common.results import TrajectoryResult
from locoman.common.scenario import Scenario
from locoman.common.trajectory import Trajectory


def load_scenario(name_or_path: str | Path) -> Scenario:
    """A shipped scene by name (``locoman scenario list``) or a TOML file, checked at the
    door; a scene that fails a check raises ``ScenarioError`` naming file, check and pair."""
    from locoman.common.door import load_checked

    return load_checked(name_or_path)


def check_scenario(name_or_path: str | Path) -> DoorReport:
    """Every door check of a scene, without raising (``locoman scenario check``)."""
    from locoman.common.door import inspect
    from locoman.common.scenario_files import load_scenario as load_unchecked

    return inspect(load_unchecked(name_or_path))


def _prefix(scenario: Scenario, sequence: Sequence[str] | str) -> Prefix:
    text = sequence if isinstance(sequence, str) else ";".join(sequence)
    return Prefix.parse(text, scenario)


def solve(scenario: Scenario, sequence: Sequence[str] | str) -> TrajectoryResult:
    """Problem (8) (the kinematic feasibility NLP, J_kin of eq. 12) for the sequence's
    configurations, then problem (10) (the trajectory optimisation, J_TO of eq. 15) from
    them; ``result.validated`` says the solver converged and the validator accepted it."""
    from locoman.workers.trajopt import solve_sequence

    return solve_sequence(scenario, _prefix(scenario, sequence))


def validate(trajectory: Trajectory, scenario: Scenario | None = None):
    """The validator's report on a trajectory (``ValidationReport``: ``valid``, each check's
    worst value and tolerance); ``scenario`` defaults to the one embedded in the file."""
    from locoman.workers.validate import validate as check

    return check(trajectory, scenario)


def simulate(trajectory: Trajectory, controller: str = "pd", settle: float = 1.0):
    """Roll a validated plan out in MuJoCo with a controller and no hidden forces; the
    ``Simulation`` carries the verdict (``executed`` and why not) and the rollout."""
    from locoman.workers.simulate import simulate as rollout

    return rollout(trajectory, controller=controller, settle=settle)


def search(
    scenario: str | Path,
    *,
    iterations: int | None = None,
    seed: int | None = None,
    workers: int | None = None,
    db: str | Path | None = None,
    rules: str | None = None,
    time_limit_s: float | None = None,
) -> dict:
    """One search end to end on this machine (``locoman run``): an embedded coordinator,
    ``workers`` spawned worker processes, the tree in the SQLite file ``db``; returns the
    summary (``run_id``, counts, ``solution_list``). ``rules``: a ``[search] rules`` preset
    instead of the file's."""
    from locoman.coordinator.queue.runner import run_embedded

    return run_embedded(
        scenario,
        iterations=iterations,
        seed=seed,
        workers=workers,
        db=db,
        search=None if rules is None else {"rules": rules},
        time_limit_s=time_limit_s,
    )


@dataclass(frozen=True)
class Solution:
    """One trajectory optimisation of a goal-reaching prefix, as ``locoman solutions``
    lists it: costs J_kin, J_TO and ``cost`` = J_kin + J_TO (eq. 13), ``durations`` [s]."""

    id: int
    node_id: int
    validated: bool
    family: str | None
    modes: tuple[str, ...]
    cost: float
    j_kin: float | None
    j_to: float | None
    durations: tuple[float, ...]
    solve_time_s: float | None
    status: str
    sim: str


class Database:
    """A read-only view of a locoman SQLite file (``open_database``); its tables are also
    open to SQL (``query``; ``locoman schema`` lists them)."""

    def __init__(self, db: str | Path) -> None:
        from locoman.coordinator.store import open_reader

        self.path = Path(db)
        self._engine = open_reader(db)

    def __enter__(self) -> Database:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self._engine.dispose()

    def runs(self) -> list[dict]:
        """Every run at a glance (what ``locoman status`` prints), oldest first."""
        from locoman.coordinator import reports, store
        from locoman.coordinator.store.schema import RUN_STATUSES

        with self._engine.connect() as conn:
            return [reports.progress(conn, i) for i in store.run_ids(conn, RUN_STATUSES)]

    def solutions(self, run_id: int) -> list[Solution]:
        """A run's solutions, validated first, then by cost (eq. 13)."""
        from locoman.coordinator import reports

        names = {f.name for f in fields(Solution)}
        with self._engine.connect() as conn:
            rows = reports.list_solutions(conn, run_id)
        return [
            Solution(
                **{
                    k: tuple(v) if k in ("modes", "durations") else v
                    for k, v in row.items()
                    if k in names
                }
            )
            for row in rows
        ]

    def trajectory(self, solution_id: int) -> Trajectory:
        """A solution's trajectory (the file contract of docs/trajectory.md)."""
        from locoman.coordinator import reports

        with self._engine.connect() as conn:
            return reports.solution_trajectory(conn, solution_id)

    def query(self, sql: str) -> tuple[list[str], list[tuple]]:
        """A read-only SQL query: its column names and rows (``locoman query``)."""
        from locoman.coordinator.reports import readonly_query

        return readonly_query(self.path, sql)


def open_database(db: str | Path) -> Database:
    """The runs, solutions and trajectories of a locoman database file, read-only."""
    if not Path(db).is_file():
        raise LocomanError(f"no locoman database at {db}")
    return Database(db)


def show(trajectory: Trajectory, out: str | Path, title: str = "locoman") -> Path:
    """Write one self-contained HTML page that plays the trajectory (``locoman show``)."""
    from locoman.viewer.page import Playback, write_show

    write_show([Playback("1", title, trajectory)], out, heading=title)
    return Path(out)
