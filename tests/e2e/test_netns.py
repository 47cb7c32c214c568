"""A run across two network namespaces: coordinator in one, workers in the other.

The test creates its own namespaces joined by a veth pair with addresses of its own
(10.200.N.1 and 10.200.N.2); no traffic leaves them. It needs root (CI runs as root)."""

from __future__ import annotations

import os
import shutil
import subprocess

import pytest

from tests.e2e.cluster import Proc, invariants, locoman, progress, wait_until


def _sh(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(args, capture_output=True, text=True)


@pytest.fixture
def namespaces():
    """(coordinator namespace, worker namespace, coordinator address); removed after."""
    if os.geteuid() != 0:
        pytest.skip("needs root to create network namespaces (CI runs as root)")
    if shutil.which("ip") is None:
        pytest.skip("the `ip` tool (iproute2) is not installed")
    tag = os.getpid() % 100000
    net = 1 + os.getpid() % 250
    a, b = f"lm{tag}c", f"lm{tag}w"
    va, vb = f"lmv{tag}c", f"lmv{tag}w"
    steps = [
        ("netns", "add", a),
        ("netns", "add", b),
        ("link", "add", va, "type", "veth", "peer", "name", vb),
        ("link", "set", va, "netns", a),
        ("link", "set", vb, "netns", b),
        ("-n", a, "addr", "add", f"10.200.{net}.1/24", "dev", va),
        ("-n", b, "addr", "add", f"10.200.{net}.2/24", "dev", vb),
        ("-n", a, "link", "set", va, "up"),
        ("-n", b, "link", "set", vb, "up"),
        ("-n", a, "link", "set", "lo", "up"),
        ("-n", b, "link", "set", "lo", "up"),
    ]
    try:
        for step in steps:
            out = _sh("ip", *step)
            if out.returncode != 0:
                pytest.skip(f"cannot set up namespaces (ip {' '.join(step)}): {out.stderr.strip()}")
        yield a, b, f"10.200.{net}.1"
    finally:
        _sh("ip", "netns", "del", a)
        _sh("ip", "netns", "del", b)


def test_run_across_two_network_namespaces(namespaces, tmp_path):
    """Coordinator in one namespace, two workers in another, over the veth pair: the run
    completes with the tree invariants."""
    ns_coord, ns_workers, address = namespaces
    db, ep = str(tmp_path / "ns.db"), f"tcp/{address}:7447"
    coord = Proc(
        "coordinator",
        "--db",
        db,
        "--listen",
        ep,
        "--cluster",
        "ns",
        prefix=("ip", "netns", "exec", ns_coord),
    )
    workers = Proc(
        "worker",
        "--count",
        "2",
        "--connect",
        ep,
        "--cluster",
        "ns",
        "--solver",
        "instant",
        prefix=("ip", "netns", "exec", ns_workers),
    )
    try:
        coord.wait_line(r"coordinator \w+: db ")
        run_id = int(locoman("submit", "scenario1", "--iterations", "20", "--db", db).stdout)
        wait_until(lambda: progress(db, run_id)["status"] == "done", 90, "run done")
        hosts = locoman("workers", "--db", db, "--json")
        assert hosts.returncode == 0 and hosts.stdout.count('"status": "live"') == 2
    finally:
        assert workers.stop() == 0, workers.stderr
        assert coord.stop() == 0, coord.stderr
    assert len(invariants(db, run_id)) == 21
    assert "connected to " + ep in workers.stderr
