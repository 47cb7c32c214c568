"""What the dashboard page shows, as typed views built on one read-only connection.

``state(conn, ...)`` is the document the page polls (``/api/state``): every run with its
search rules and status (``RunRow``), and for the selected run a ``RunView``: the
discovery curve (``Curve``: when each TO solve returned and which validated), the tree
per depth, the kinematic and TO solve-time distributions (``Distribution``), the
behaviour families with their best solution, and the solutions table after its filters.
With two runs chosen it carries their ``Comparison`` (``coordinator.dashboard.compare``).
Times are seconds; instants are seconds since the run started.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass

from sqlalchemy import Connection

from locoman.common.errors import LocomanError
from locoman.common.search_rules import recorded_rules
from locoman.common.statuses import RunStatus
from locoman.coordinator import reports, store
from locoman.coordinator.dashboard.compare import Comparison, RunSummary, compare, run_summary
from locoman.coordinator.dashboard.jsonable import finite
from locoman.coordinator.store.dashboard_reads import run_rows, solve_returns

VERDICTS = ("all", "validated", "failed")
#: run statuses after which nothing changes a run's views
ENDED = (RunStatus.DONE, RunStatus.EXHAUSTED, RunStatus.FAILED)
#: rows of the solutions table sent at most (the count of all that match is sent too)
SOLUTIONS_SHOWN = 200
#: bins of a solve-time histogram at most
BINS = 20


@dataclass(frozen=True)
class Rules:
    """A run's search rules: the ``[search]`` preset and its three keys (None when the
    recorded scenario does not parse), and the run row's depth, β, seed and switches."""

    rules: str | None
    expansion: str | None
    order: str | None
    goal_only_at_limit: bool | None
    depth: int
    beta: float
    seed: int
    use_cache: bool
    simulate: bool


@dataclass(frozen=True)
class RunRow:
    """One run of the runs table."""

    run_id: int
    scenario: str
    status: str
    reason: str | None
    rules: Rules
    iterations: int  # completed expansions
    budget: int
    feasible: int
    pruned: int
    solutions: int  # TO solves returned
    validated: int
    first_solution_s: float | None
    elapsed_s: float


@dataclass(frozen=True)
class Curve:
    """The discovery curve: ``to_s`` when each TO solve returned, ``validated_s`` when each
    validated one did, ``first_solution_s`` the first of those, ``elapsed_s`` the run's
    time so far (the curve's right end)."""

    to_s: list[float]
    validated_s: list[float]
    first_solution_s: float | None
    elapsed_s: float


@dataclass(frozen=True)
class Distribution:
    """Solve times [s] of one job kind: count, total, quantiles and a histogram
    (``edges`` has one more entry than ``counts``; both empty without jobs)."""

    kind: str
    count: int
    total_s: float
    p10_s: float | None
    median_s: float | None
    p90_s: float | None
    max_s: float | None
    edges: list[float]
    counts: list[int]


@dataclass(frozen=True)
class DepthRow:
    depth: int
    nodes: int
    feasible: int
    pruned: int
    failed: int
    goal: int


@dataclass(frozen=True)
class FamilyRow:
    """A behaviour family: validated solutions, its best (lowest J) solution to play, and
    how many were rolled out in MuJoCo and executed."""

    family: str
    count: int
    best: int
    simulated: int
    executed: int


@dataclass(frozen=True)
class SolutionRow:
    id: int
    validated: bool
    family: str
    cost: float  # J = J_kin + J_TO
    j_kin: float | None
    j_to: float | None
    solve_time_s: float | None
    sim: str
    modes: int  # c_0 … c_d: d + 1 modes
    has_trajectory: bool


@dataclass(frozen=True)
class RunView:
    """The selected run: its row and everything below the runs table."""

    run: RunRow
    curve: Curve
    depths: list[DepthRow]
    kin: Distribution
    to: Distribution
    families: list[FamilyRow]
    family_names: list[str]  # of every solution, validated or not (the filter's options)
    solutions: list[SolutionRow]  # at most SOLUTIONS_SHOWN, after the filters
    solutions_matching: int


@dataclass(frozen=True)
class State:
    """The document the page polls."""

    db: str
    now: float  # Unix time [s]
    coordinator_live: bool
    runs: list[RunRow]
    run: RunView | None
    compare: Comparison | None

    def to_json(self) -> dict:
        """The document as JSON values (a non-finite number, which JSON cannot hold, as
        null)."""
        return finite(asdict(self))


def _elapsed(row: dict, now: float) -> float:
    start = row["started_at"]
    if start is None:
        return 0.0
    return (row["finished_at"] or now) - start


def _rules(row: dict) -> Rules:
    found = recorded_rules(row["scenario_text"]) or {}
    return Rules(
        rules=found.get("rules"),
        expansion=found.get("expansion"),
        order=found.get("order"),
        goal_only_at_limit=found.get("goal_only_at_limit"),
        depth=row["depth"],
        beta=row["beta"],
        seed=row["seed"],
        use_cache=bool(row["use_cache"]),
        simulate=bool(row["simulate"]),
    )


def _run_row(row: dict, now: float) -> RunRow:
    first = row["first_validated_at"]
    start = row["started_at"]
    return RunRow(
        run_id=row["id"],
        scenario=row["scenario"],
        status=row["status"],
        reason=row["reason"],
        rules=_rules(row),
        iterations=row["iterations_done"],
        budget=row["iterations"],
        feasible=row["feasible"],
        pruned=row["pruned"],
        solutions=row["solutions"],
        validated=row["validated"],
        first_solution_s=None if first is None or start is None else first - start,
        elapsed_s=_elapsed(row, now),
    )


def runs(conn: Connection, now: float | None = None) -> list[RunRow]:
    """Every run of the database, newest first."""
    now = time.time() if now is None else now
    return [_run_row(r, now) for r in run_rows(conn)]


def _quantile(sorted_values: list[float], q: float) -> float:
    """Linear interpolation between the closest ranks (numpy's default)."""
    pos = q * (len(sorted_values) - 1)
    lo, hi = math.floor(pos), math.ceil(pos)
    return sorted_values[lo] + (sorted_values[hi] - sorted_values[lo]) * (pos - lo)


def distribution(kind: str, values: list[float], bins: int = BINS) -> Distribution:
    """Quantiles and an equal-width histogram of ``values`` [s] over [0, max]."""
    v = sorted(values)
    if not v:
        return Distribution(kind, 0, 0.0, None, None, None, None, [], [])
    top = v[-1] if v[-1] > 0 else 1.0
    n_bins = max(1, min(bins, len(v)))
    width = top / n_bins
    edges = [k * width for k in range(n_bins)] + [top]
    counts = [0] * n_bins
    for x in v:
        counts[min(int(x / width), n_bins - 1)] += 1
    return Distribution(
        kind=kind,
        count=len(v),
        total_s=sum(v),
        p10_s=_quantile(v, 0.1),
        median_s=_quantile(v, 0.5),
        p90_s=_quantile(v, 0.9),
        max_s=v[-1],
        edges=edges,
        counts=counts,
    )


def curve(conn: Connection, row: RunRow, started_at: float | None) -> Curve:
    """The discovery curve of a run (empty before it started)."""
    if started_at is None:
        return Curve([], [], None, 0.0)
    returns = solve_returns(conn, row.run_id)
    to_s = [t - started_at for t, _ in returns]
    validated_s = [t - started_at for t, ok in returns if ok]
    return Curve(to_s, validated_s, validated_s[0] if validated_s else None, row.elapsed_s)


def _solution_row(s: dict) -> SolutionRow:
    return SolutionRow(
        id=s["id"],
        validated=s["validated"],
        family=s["family"] or reports.UNLABELLED,
        cost=s["cost"],
        j_kin=s["j_kin"],
        j_to=s["j_to"],
        solve_time_s=s["solve_time_s"],
        sim=s["sim"],
        modes=len(s["modes"]),
        has_trajectory=s["has_trajectory"],
    )


def run_view(
    conn: Connection,
    run_id: int,
    verdict: str = "all",
    family: str | None = None,
    now: float | None = None,
    rows: list[RunRow] | None = None,
) -> RunView:
    """Everything the page shows of one run; ``verdict`` (``VERDICTS``) and ``family``
    filter its solutions table; ``rows``: the run list already read at ``now``.
    ``StoreError`` for an unknown run, ``LocomanError`` for an unknown verdict."""
    if verdict not in VERDICTS:
        raise LocomanError(f"verdict {verdict!r}: one of {', '.join(VERDICTS)}")
    now = time.time() if now is None else now
    run = store.get_run(conn, run_id)
    row = next(r for r in (rows if rows is not None else runs(conn, now)) if r.run_id == run_id)
    times = reports.solve_times(conn, run_id)
    listed = reports.list_solutions(conn, run_id)
    sols = [_solution_row(s) for s in listed]
    names = sorted({s.family for s in sols})
    chosen = [
        s
        for s in sols
        if (verdict == "all" or s.validated == (verdict == "validated"))
        and (not family or s.family == family)
    ]
    return RunView(
        run=row,
        curve=curve(conn, row, run["started_at"]),
        depths=[DepthRow(**d) for d in reports.tree_by_depth(conn, run_id)],
        kin=distribution("kin", times.get("kin", [])),
        to=distribution("to", times.get("to", [])),
        families=[FamilyRow(**f) for f in reports.families(conn, run_id, listed)],
        family_names=names,
        solutions=chosen[:SOLUTIONS_SHOWN],
        solutions_matching=len(chosen),
    )


class Kept:
    """Views of ended runs (``ENDED``: nothing changes them any more), kept between polls
    so a page left open on a finished search costs the run list only; at most ``size``
    of each kind."""

    def __init__(self, size: int = 64) -> None:
        self.size = size
        self.views: dict[tuple[int, str, str | None], RunView] = {}
        self.summaries: dict[int, RunSummary] = {}

    def _keep(self, table: dict, key, value, status: str) -> None:
        if self.size and status in ENDED:
            if len(table) >= self.size:
                table.clear()
            table[key] = value

    def view(self, conn, run_id, verdict, family, now, rows) -> RunView:
        key = (run_id, verdict, family)
        if key not in self.views:
            v = run_view(conn, run_id, verdict, family, now, rows)
            self._keep(self.views, key, v, v.run.status)
            return v
        return self.views[key]

    def summary(self, conn, run_id: int, db: str) -> RunSummary:
        if run_id not in self.summaries:
            s = run_summary(conn, run_id, db)
            self._keep(self.summaries, run_id, s, s.status)
            return s
        return self.summaries[run_id]


def state(
    conn: Connection,
    db: str,
    run_id: int | None = None,
    verdict: str = "all",
    family: str | None = None,
    pair: tuple[int, int] | None = None,
    kept: Kept | None = None,
) -> State:
    """The page's document: every run, the selected one (default: the newest) and the
    comparison of ``pair`` (two run ids of this database); ``kept``: the views of ended
    runs from earlier polls (None: build everything)."""
    now = time.time()
    rows = runs(conn, now)
    if run_id is None and rows:
        run_id = rows[0].run_id
    kept = kept or Kept(size=0)
    coordinator = reports.coordinator_status(conn)
    return State(
        db=db,
        now=now,
        coordinator_live=bool(coordinator and coordinator["live"]),
        runs=rows,
        run=None if run_id is None else kept.view(conn, run_id, verdict, family, now, rows),
        compare=None if pair is None else compare(*(kept.summary(conn, i, db) for i in pair)),
    )
