"""The golden search: a seeded one-worker instant run gives the recorded tree, node by node."""

from __future__ import annotations

import json

from tests.coordinator.golden_run import GOLDEN, record


def test_golden_tree_matches_node_by_node(tmp_path):
    """Same seed, one instant worker: prefixes, statuses, visits, costs as recorded."""
    want = json.loads(GOLDEN.read_text())
    got = record(tmp_path / "golden.db")
    parts = ("nodes", "solutions", "retries")
    assert {k: v for k, v in got.items() if k not in parts} == {
        k: v for k, v in want.items() if k not in parts
    }
    assert len(got["nodes"]) == len(want["nodes"])
    for i, (g, w) in enumerate(zip(got["nodes"], want["nodes"], strict=True)):
        assert g == w, f"node {i} ({w['prefix']}) differs"
    assert got["solutions"] == want["solutions"]


def test_golden_retries_are_the_failed_siblings_of_a_validated_solve(tmp_path):
    """The retries (newer than the file) are one per failed goal prefix that has a
    validated sibling; the instant solver ignores the guess, so each fails again."""
    got = record(tmp_path / "golden.db")
    parent = lambda prefix: prefix.rsplit(";", 1)[0]  # noqa: E731
    good = {parent(s["prefix"]) for s in got["solutions"] if s["validated"]}
    failed = {s["prefix"] for s in got["solutions"] if not s["validated"]}
    want = sorted(p for p in failed if parent(p) in good)
    assert want, "the golden run has a failed goal prefix with a validated sibling"
    assert sorted(r["prefix"] for r in got["retries"]) == want
    assert not any(r["validated"] for r in got["retries"])
