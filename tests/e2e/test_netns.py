"""A run across two network namespaces: coordinator in one, workers in the other.

The test creates its own namespaces joined by a veth pair with addresses of its own
(10.200.N.1 and 10.200.N.2, the `namespaces` fixture of tests/e2e/conftest.py); no
traffic leaves them. It needs root: skipped without, but failed under CI=true."""

from __future__ import annotations

from tests.e2e.cluster import Proc, invariants, locoman, progress, wait_until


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
