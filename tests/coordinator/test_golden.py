"""The golden search: a seeded one-worker instant run gives the recorded tree, node by node."""

from __future__ import annotations

import json

from tests.coordinator.golden_run import GOLDEN, record


def test_golden_tree_matches_node_by_node(tmp_path):
    """Same seed, one instant worker: prefixes, statuses, visits, costs as recorded."""
    want = json.loads(GOLDEN.read_text())
    got = record(tmp_path / "golden.db")
    assert {k: v for k, v in got.items() if k not in ("nodes", "solutions")} == {
        k: v for k, v in want.items() if k not in ("nodes", "solutions")
    }
    assert len(got["nodes"]) == len(want["nodes"])
    for i, (g, w) in enumerate(zip(got["nodes"], want["nodes"], strict=True)):
        assert g == w, f"node {i} ({w['prefix']}) differs"
    assert got["solutions"] == want["solutions"]
