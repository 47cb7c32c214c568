"""Traces recorded from a search database: what ``locoman trace`` writes.

``record_trace`` reads a database read-only (``store.trace_rows``) into a
``common.trace_file.Trace``; ``write_trace`` saves it as the file the ``replay`` test
solver answers from (``--solver replay:OUT.trace``). Workers read only that file: they
never touch the database.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from locoman.common.errors import LocomanError
from locoman.common.trace_file import SUFFIX, Trace
from locoman.coordinator import store
from locoman.coordinator.store.trace_rows import read_trace


@dataclass(frozen=True)
class TraceSummary:
    """What ``write_trace`` wrote: the file, its source, its counts and size [bytes]."""

    file: str
    source: str
    kin: int
    to: int
    bytes: int

    def to_dict(self) -> dict:
        """The JSON form of ``locoman trace --json``."""
        return dict(vars(self))


def record_trace(db: str | Path, run_id: int | None = None) -> Trace:
    """The recorded answers of run ``run_id`` of ``db`` (every run when None, the first
    recorded answer of a prefix first); ``LocomanError`` when none is recorded."""
    source = f"{db} run {run_id}" if run_id is not None else f"{db} (every run)"
    engine = store.open_reader(db)
    try:
        with engine.connect() as conn:
            trace = read_trace(conn, run_id, source=source)
    finally:
        engine.dispose()
    if not trace.kin:
        raise LocomanError(f"{source}: records no expanded node (nothing to replay)")
    return trace


def write_trace(db: str | Path, out: str | Path, run_id: int | None = None) -> TraceSummary:
    """Record the trace of ``db`` (run ``run_id``, or every run) into ``out`` (``.trace``)."""
    p = Path(out)
    if p.suffix != SUFFIX:
        raise LocomanError(f"{out}: the trace file must end in {SUFFIX}")
    if not p.resolve().parent.is_dir():
        raise LocomanError(f"{out}: directory {p.parent} does not exist")
    trace = record_trace(db, run_id)
    trace.save(p)
    return TraceSummary(
        file=str(p),
        source=trace.source,
        kin=len(trace.kin),
        to=sum(len(r) for r in trace.to.values()),
        bytes=p.stat().st_size,
    )
