"""Two runs side by side: what ``locoman compare`` prints and the dashboard's comparison view.

A run is named by a ``RunRef``: ``RUN`` (a run id in the ``--db`` database) or
``DB:RUN`` (a run of another database file, so runs of two files compare too). One
function, ``compare``, builds the ``Comparison`` both faces show: the search rules, the
tree's counts, TO solves and validated solutions, the time to the first validated
solution, the behaviour families and the median solve times.
"""

from __future__ import annotations

import statistics
from dataclasses import asdict, dataclass, field

from sqlalchemy import Connection

from locoman.common.errors import LocomanError
from locoman.coordinator import reports, store
from locoman.coordinator.dashboard.jsonable import finite
from locoman.coordinator.store.dashboard_reads import first_validated_at


@dataclass(frozen=True)
class RunRef:
    """A run of a database: ``db`` (a path or SQLAlchemy URL), ``run_id``."""

    db: str
    run_id: int

    @classmethod
    def parse(cls, text: str, default_db: str) -> RunRef:
        """``RUN`` (in ``default_db``) or ``DB:RUN``; a bad one is a one-line ``LocomanError``."""
        db, sep, tail = text.rpartition(":")
        run = tail if sep else text
        if not run.isdigit() or (sep and not db):
            raise LocomanError(f"{text!r}: not a run (RUN or DB:RUN, RUN a run id)")
        return cls(db if sep else default_db, int(run))

    @property
    def label(self) -> str:
        return f"run {self.run_id}"


@dataclass(frozen=True)
class RunSummary:
    """One run's figures for a comparison (times [s]; None where there is none yet)."""

    db: str
    run_id: int
    scenario: str
    status: str
    rules: str  # the preset: discovery, paper or custom
    expansion: str | None
    order: str | None
    goal_only_at_limit: bool | None
    depth: int
    seed: int
    iterations: int  # completed expansions
    budget: int
    feasible: int
    pruned: int
    to_solves: int
    validated: int
    first_solution_s: float | None  # first validated solution after the run's start
    elapsed_s: float
    families: dict[str, int] = field(default_factory=dict)  # validated, per family
    kin_median_s: float | None = None
    to_median_s: float | None = None


def _median(values: list[float]) -> float | None:
    return statistics.median(values) if values else None


def first_solution_s(conn: Connection, run_id: int, started_at: float | None) -> float | None:
    """Seconds from the run's start to its first validated solution (None: none yet)."""
    if started_at is None:
        return None
    first = first_validated_at(conn, run_id)
    return None if first is None else first - started_at


def run_summary(conn: Connection, run_id: int, db: str = "") -> RunSummary:
    """The summary of run ``run_id`` (``StoreError`` for an unknown run)."""
    p = reports.progress(conn, run_id)
    run = store.get_run(conn, run_id)
    rules = p["search_rules"] or {}
    times = reports.solve_times(conn, run_id)
    return RunSummary(
        db=db,
        run_id=run_id,
        scenario=p["scenario"],
        status=p["status"],
        rules=rules.get("rules", "?"),
        expansion=rules.get("expansion"),
        order=rules.get("order"),
        goal_only_at_limit=rules.get("goal_only_at_limit"),
        depth=p["depth"],
        seed=p["seed"],
        iterations=p["iterations"],
        budget=p["budget"],
        feasible=p["feasible"],
        pruned=p["pruned"],
        to_solves=p["solutions"],
        validated=p["validated"],
        first_solution_s=first_solution_s(conn, run_id, run["started_at"]),
        elapsed_s=p["elapsed_s"],
        families=reports.family_counts(conn, run_id),
        kin_median_s=_median(times.get("kin", [])),
        to_median_s=_median(times.get("to", [])),
    )


#: the rows of a comparison: (RunSummary field, label)
ROWS = (
    ("scenario", "scenario"),
    ("status", "status"),
    ("rules", "rules"),
    ("expansion", "expansion"),
    ("order", "order"),
    ("goal_only_at_limit", "goal only at limit"),
    ("depth", "depth"),
    ("seed", "seed"),
    ("iterations", "iterations"),
    ("budget", "budget"),
    ("feasible", "feasible nodes"),
    ("pruned", "pruned nodes"),
    ("to_solves", "TO solves"),
    ("validated", "validated"),
    ("first_solution_s", "first solution [s]"),
    ("elapsed_s", "elapsed [s]"),
    ("kin_median_s", "kin median [s]"),
    ("to_median_s", "TO median [s]"),
)
FAMILY_ROW = "family: "


@dataclass(frozen=True)
class ComparisonRow:
    """One line of a comparison: ``key`` (a ``RunSummary`` field, or ``family: NAME``),
    its label and the two runs' values."""

    key: str
    label: str
    a: object
    b: object


@dataclass(frozen=True)
class Comparison:
    """Runs ``a`` and ``b`` and their rows: ``ROWS``, the number of families, then one
    row per behaviour family of either run (validated solutions; 0 where a run has none)."""

    a: RunSummary
    b: RunSummary
    rows: list[ComparisonRow]

    def to_json(self) -> dict:
        """The comparison as JSON values (a non-finite number as null)."""
        return finite(asdict(self))


def compare(a: RunSummary, b: RunSummary) -> Comparison:
    """The comparison of two run summaries (the one function both faces call)."""
    rows = [ComparisonRow(k, label, getattr(a, k), getattr(b, k)) for k, label in ROWS]
    rows.append(ComparisonRow("families", "families", len(a.families), len(b.families)))
    both = {n: a.families.get(n, 0) + b.families.get(n, 0) for n in {*a.families, *b.families}}
    names = sorted(both, key=lambda n: (-both[n], n))  # most validated solutions first
    rows += [
        ComparisonRow(FAMILY_ROW + n, FAMILY_ROW + n, a.families.get(n, 0), b.families.get(n, 0))
        for n in names
    ]
    return Comparison(a, b, rows)


def compare_refs(a: RunRef, b: RunRef) -> Comparison:
    """Read both runs (each from its own database, read-only) and compare them."""
    summaries = []
    for ref in (a, b):
        engine = store.open_reader(ref.db)
        try:
            with engine.connect() as conn:
                summaries.append(run_summary(conn, ref.run_id, ref.db))
        finally:
            engine.dispose()
    return compare(*summaries)


def cell(value: object) -> str:
    """A comparison value as the table prints it."""
    if value is None:
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.3g}" if abs(value) < 100 else f"{value:.1f}"
    return str(value)


def comparison_table(c: Comparison) -> str:
    """The comparison as a plain text table, one row per line."""
    heads = [f"run {c.a.run_id}", f"run {c.b.run_id}"]
    if c.a.db != c.b.db:
        heads = [f"{c.a.db}:{c.a.run_id}", f"{c.b.db}:{c.b.run_id}"]
    lines = [("", *heads)] + [(r.label, cell(r.a), cell(r.b)) for r in c.rows]
    widths = [max(len(line[k]) for line in lines) for k in range(3)]
    return "\n".join(
        f"{label:<{widths[0]}}  {a:>{widths[1]}}  {b:>{widths[2]}}".rstrip()
        for label, a, b in lines
    )
