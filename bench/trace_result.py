"""The walk of one result through the coordinator's modules, counted with ``sys.setprofile``.

A scheduler on a temporary SQLite file with a stub Zenoh session (``put`` only records)
leases the first kin job of a seeded scenario-1 run to one fake worker; the worker's
answer is the instant solver's (``workers.fakes``), relabelled so that the shared result
cache keeps it. Two calls are traced:

- ``wire``: the scheduler's result handler applying that ``KinResult``;
- ``replay``: a second run of the same scenario and seed selects the same prefix, and
  the cache answers it.

Two walks are counted from the same profile events (frames of modules under
``coordinator`` and ``common``; the standard library and SQLAlchemy are transparent):

- by module: every project module, ``common`` included;
- by coordinator module: the coordinator's modules, ``common`` frames belonging to
  their caller's module;
- by part: the coordinator's parts (a subpackage such as ``coordinator.store``, or a
  top-level module); ``common`` frames belong to their caller's part, being the shared
  domain library every part calls.

The *chain* is the sequence of units control is in, each change one step. *Returns to a
unit already left* counts the return events that bring control back into another unit
than the one returning: each is a unit that execution had left for another and comes
back to. The target is the count by part. ``--json`` writes
``bench/results/result_walk.json`` (keeping its ``baseline``, the flat coordinator's
walk before it had parts, when one is there); the counts are of calls, not time, so a run is
deterministic.

    python bench/trace_result.py [--json]
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import json
import subprocess
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from locoman.common.messages import Job, KinResult, Ready, decode  # noqa: E402
from locoman.common.transport import Keys  # noqa: E402
from locoman.workers.fakes import instant_kin  # noqa: E402

PROJECT = ("coordinator", "common")
OUT = ROOT / "bench" / "results" / "result_walk.json"
WORKER = "w1"


@dataclasses.dataclass
class Walk:
    """The modules one traced call went through, at one granularity."""

    chain: list[str]
    returns_to_left: int

    @property
    def modules(self) -> list[str]:
        return sorted(set(self.chain))


def _module(frame) -> str | None:
    name = frame.f_globals.get("__name__", "").removeprefix("locoman.")
    return name if name.split(".")[0] in PROJECT else None


def coordinator_module(module: str) -> str | None:
    """``module`` if it is the coordinator's; None for ``common`` (see ``part``)."""
    return module if module.split(".")[0] == "coordinator" else None


def part(module: str) -> str | None:
    """The part of the coordinator that owns ``module``: its subpackage
    (``coordinator.store``), a top-level module as itself; None for ``common``, the shared
    domain library every part calls (it is transparent to the walk of parts)."""
    names = module.split(".")
    return None if names[0] == "common" else ".".join(names[:2])


Events = list[tuple[str, str]]


def record(call: Callable[[], object]) -> tuple[object, Events]:
    """Run ``call()`` under ``sys.setprofile``: its value and the (event, module) pairs of
    the project frames it called and returned from."""
    events: Events = []

    def profile(frame, event, _arg):
        if event in ("call", "return"):
            module = _module(frame)
            if module is not None:
                events.append((event, module))

    sys.setprofile(profile)
    try:
        value = call()
    finally:
        sys.setprofile(None)
    return value, events


def walk(events: Events, unit: Callable[[str], str | None] = lambda m: m) -> Walk:
    """The chain of ``unit``s (module, or ``part``) control went through, and how many
    return events brought control back into a unit other than the one returning. A
    frame whose unit is None belongs to its caller's unit."""
    stack: list[str | None] = []
    chain: list[str] = []
    returns = 0
    for event, module in events:
        if event == "call":
            here = unit(module)
            stack.append(here if here is not None else (stack[-1] if stack else None))
            if stack[-1] is not None and (not chain or chain[-1] != stack[-1]):
                chain.append(stack[-1])
            continue
        if not stack:  # the traced call's own return into the bench
            continue
        left = stack.pop()
        if stack and stack[-1] is not None and left is not None and stack[-1] != left:
            returns += 1
            if chain[-1] != stack[-1]:
                chain.append(stack[-1])
    return Walk(chain, returns)


class StubSession:
    """The part of a Zenoh session the scheduler uses while it dispatches: ``put``."""

    def __init__(self) -> None:
        self.sent: list[tuple[str, bytes]] = []

    def put(self, key: str, payload: bytes) -> None:
        self.sent.append((key, payload))


def _answer(job: Job) -> KinResult:
    """The instant solver's result, under a solver name the cache keeps."""
    msg = instant_kin(job, WORKER)
    result = dataclasses.replace(msg.result, solver="trace")
    return dataclasses.replace(msg, result=result, token=job.token)


def measure(db: Path) -> dict[str, Events]:
    from locoman.coordinator import store
    from locoman.coordinator.queue import scheduler as scheduler_mod
    from locoman.coordinator.queue.service import submit_run

    engine = store.open_store(db)
    keys = Keys("trace")
    session = StubSession()
    sched = scheduler_mod.Scheduler(engine, session, keys)
    first = submit_run(engine, "scenario1", iterations=20, depth=3, seed=5)
    sched.add_run(first)
    sched._handle(("live", "PUT", keys.worker_token("any", WORKER)))
    sched._handle(("ready", Ready(worker=WORKER, kind="any").encode()))
    sched.dispatch()
    job = decode(session.sent[-1][1])
    assert isinstance(job, Job) and job.kind == "kin", job
    answer = _answer(job)
    _, wire = record(lambda: sched._on_result(answer))

    second = submit_run(engine, "scenario1", iterations=20, depth=3, seed=5)
    owner = sched.add_run(second)
    with sched.begin() as conn:
        queued = owner.choose(conn)
    sched.jobs[queued.id] = queued
    hit, replay = record(lambda: sched.dispatcher.replay(queued))
    assert hit, "the second run's first job was not answered by the cache"
    engine.dispose()
    return {"wire": wire, "replay": replay}


def _commit() -> str:
    out = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True
    )
    return out.stdout.strip()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--json", action="store_true", help=f"write {OUT.relative_to(ROOT)}")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        traced = measure(Path(tmp) / "trace.db")
    record_ = {
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "commit": _commit(),
        "command": "python bench/trace_result.py --json",
    }
    for name, events in traced.items():
        by_module, by_part = walk(events), walk(events, part)
        own = walk(events, coordinator_module)
        print(f"{name}: {len(by_module.modules)} modules, {by_module.returns_to_left} returns "
              f"to a module already left; {len(own.modules)} coordinator modules, "
              f"{own.returns_to_left} returns; {len(by_part.modules)} parts, "
              f"{by_part.returns_to_left} returns to a part already left")  # fmt: skip
        print("  parts: " + " -> ".join(by_part.chain))
        print("  coordinator modules: " + " -> ".join(own.chain))
        record_[name] = {
            "modules": by_module.modules,
            "returns_to_module_left": by_module.returns_to_left,
            "coordinator_modules": own.modules,
            "returns_to_coordinator_module_left": own.returns_to_left,
            "coordinator_module_chain": own.chain,
            "parts": by_part.modules,
            "returns_to_part_left": by_part.returns_to_left,
            "part_chain": by_part.chain,
        }
    if args.json:
        OUT.parent.mkdir(exist_ok=True)
        if OUT.exists() and "baseline" in (old := json.loads(OUT.read_text())):
            record_["baseline"] = old["baseline"]  # the measurement before the refactor
        OUT.write_text(json.dumps(record_, indent=1) + "\n")


if __name__ == "__main__":
    main()
