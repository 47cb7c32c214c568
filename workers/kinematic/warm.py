"""Warm the kinematic cache in the foreground: what ``locoman compile`` runs.

For each scenario and each depth up to ``LOCOMAN_KIN_COMPILE`` (or ``--depth``), the
cache entry is loaded from disk if present, else compiled here (``compile_locked``,
gcc under the supervisor: a killed ``locoman compile`` takes gcc with it). An entry
that another process compiles is waited for; if that compile ends without the entry,
it is compiled here. A failed compile of an earlier background attempt is retried.
Scenarios that share an NLP structure share one entry, so shipped scenarios mostly
map to one depth-1 entry.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

from locoman.common.scenario import Scenario
from locoman.workers.kinematic.compile_entry import (
    EntrySpec,
    compile_locked,
    holder,
    kin_spec,
    mark_held,
    try_lock,
)

#: Seconds between looks at a lock another process holds.
POLL_S = 0.5


@dataclass
class Warmed:
    """The outcome for one entry: ``cached`` (was on disk), ``compiled`` (here or by the
    process waited for) or ``failed`` (``error`` says why); ``seconds`` [s] spent."""

    entry: str
    depth: int
    scenarios: list[str]
    state: str
    seconds: float
    error: str = ""

    def to_dict(self) -> dict:
        return dict(vars(self))


def entries(scenarios: dict[str, Scenario], depth: int) -> list[tuple[EntrySpec, list[str]]]:
    """The distinct entries of ``scenarios`` (name → scenario) for depths 1..``depth``
    (at most each scenario's depth limit), each with the names that use it."""
    found: dict[str, tuple[EntrySpec, list[str]]] = {}
    for d in range(1, min(depth, max((s.search.depth for s in scenarios.values()), default=0)) + 1):
        for name, sc in scenarios.items():
            if d > sc.search.depth:
                continue
            spec = kin_spec(sc, d)
            found.setdefault(str(spec.folder), (spec, []))[1].append(name)
    return list(found.values())


def warm(spec: EntrySpec, phase: Callable[[str], None] = lambda _: None) -> tuple[str, str]:
    """Make ``spec``'s entry exist: (``cached`` | ``compiled`` | ``failed``, error)."""
    if spec.done():
        return "cached", ""
    while True:
        fh = try_lock(spec)
        if fh is not None:
            break
        phase(f"waiting for process {holder(spec).split(' ')[0] or '?'}")
        time.sleep(POLL_S)
    try:
        mark_held(fh)
        if spec.done():
            return "compiled", ""
        spec.failed.unlink(missing_ok=True)
        phase("building and compiling")
        try:
            compile_locked(spec)
        except OSError as exc:
            return "failed", str(exc).strip().splitlines()[0] if str(exc).strip() else "failed"
        return "compiled", ""
    finally:
        fh.close()


def warm_all(
    todo: list[tuple[EntrySpec, list[str]]],
    phase: Callable[[int, str], None] = lambda i, _: None,
) -> list[Warmed]:
    """``warm`` every entry in turn; ``phase(i, text)`` reports entry i's progress."""
    out = []
    for i, (spec, names) in enumerate(todo):
        t = time.perf_counter()
        state, error = warm(spec, lambda text, i=i: phase(i, text))
        seconds = time.perf_counter() - t
        out.append(Warmed(spec.folder.name, spec.depth, names, state, seconds, error))
        phase(i, state)
    return out
