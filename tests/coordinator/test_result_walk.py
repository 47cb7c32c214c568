"""The walk of one result through the coordinator's parts (``bench/trace_result.py``):
counted calls, not time, so the bound is deterministic."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parents[2] / "bench" / "trace_result.py"
MAX_RETURNS_TO_A_PART_LEFT = 8


def _bench():
    spec = importlib.util.spec_from_file_location("trace_result", BENCH)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def test_a_result_returns_to_a_part_already_left_at_most_eight_times(tmp_path):
    """A kin result off the wire and a cache replay of one each come back into a part
    of the coordinator it had left (queue, store, owners, search) at most 8 times."""
    bench = _bench()
    traced = bench.measure(tmp_path / "walk.db")
    for name in ("wire", "replay"):
        walk = bench.walk(traced[name], bench.part)
        assert walk.returns_to_left <= MAX_RETURNS_TO_A_PART_LEFT, (name, walk.chain)
        assert walk.chain[0] == "coordinator.queue" and walk.chain[-1] == "coordinator.queue"


def test_the_walk_counts_returns_into_another_unit():
    """A -> B -> A is one return to a unit already left; a call within a unit is none;
    a ``common`` frame belongs to its caller's part."""
    bench = _bench()
    events = [
        ("call", "coordinator.queue.gate"),
        ("call", "coordinator.queue.scheduler"),
        ("return", "coordinator.queue.scheduler"),
        ("call", "coordinator.store.job_rows"),
        ("call", "common.modes"),
        ("return", "common.modes"),
        ("return", "coordinator.store.job_rows"),
        ("return", "coordinator.queue.gate"),
    ]
    walk = bench.walk(events, bench.part)
    assert walk.returns_to_left == 1
    assert walk.chain == ["coordinator.queue", "coordinator.store", "coordinator.queue"]
    assert bench.walk(events).returns_to_left == 3
