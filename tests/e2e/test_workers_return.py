"""Workers that come back: connect retry, giving up, respawned children, `locoman workers`."""

from __future__ import annotations

import json
import os
import signal

from locoman.common.transport import free_local_endpoint
from tests.e2e.cluster import Proc, invariants, locoman, progress, read, wait_until


def test_worker_started_before_the_coordinator_connects_when_it_is_up(tmp_path):
    """A worker retries (logged) until the coordinator listens, then serves a run."""
    db, ep = str(tmp_path / "early.db"), free_local_endpoint()
    worker = Proc(
        "worker", "--count", "1", "--connect", ep, "--cluster", "w1", "--solver", "instant"
    )
    coord = None
    try:
        worker.wait_line(r"not reachable \(attempt 2\)")
        coord = Proc("coordinator", "--db", db, "--listen", ep, "--cluster", "w1")
        worker.wait_line(r"connected to .* \(attempt \d+\)", timeout=30)
        out = locoman("submit", "scenario1", "--iterations", "10", "--db", db, "--wait", "--json")
        assert out.returncode == 0, out.stderr + worker.stderr
        assert json.loads(out.stdout)["status"] == "done"
    finally:
        assert worker.stop() == 0, worker.stderr
        if coord is not None:
            assert coord.stop() == 0, coord.stderr


def test_worker_gives_up_with_a_non_zero_exit():
    """With no coordinator, a pool gives up after --connect-timeout and exits non-zero."""
    out = locoman(
        "worker",
        "--count",
        "2",
        "--connect",
        free_local_endpoint(),
        "--connect-timeout",
        "1",
        "--solver",
        "instant",
        timeout=60,
    )
    assert out.returncode == 2, out.stderr
    assert "gave up connecting" in out.stderr and "Traceback" not in out.stderr
    assert out.stderr.strip().splitlines()[-1].startswith("error: ")


def test_sigkilled_pool_child_is_respawned_and_no_job_is_lost(tmp_path):
    """SIGKILL a pool child mid-job: the pool logs and respawns it, the coordinator logs
    the leave and the join, `locoman workers` lists the live ones, the run completes."""
    db, ep = str(tmp_path / "respawn.db"), free_local_endpoint()
    coord = Proc("coordinator", "--db", db, "--listen", ep, "--cluster", "w3")
    pool = Proc(
        "worker", "--count", "2", "--connect", ep, "--cluster", "w3", "--solver", "sleep:0.4"
    )
    try:
        coord.wait_line(r"coordinator \w+: db ")
        run_id = int(locoman("submit", "scenario1", "--iterations", "40", "--db", db).stdout)
        wait_until(lambda: len(_live(db)) == 2, 30, "two live workers")
        listed = _live(db)
        assert {w["kind"] for w in listed} == {"any"} and all(w["host"] for w in listed)
        assert {w["pid"] for w in listed} == {int(w["id"].split("-")[-2]) for w in listed}
        wait_until(lambda: _holder(db) is not None, 30, "a leased job")
        victim = _holder(db)
        os.kill(int(victim.split("-")[-2]), signal.SIGKILL)
        pool.wait_line(r"died \(exit code -9\); respawned as pid \d+")
        coord.wait_line(rf"worker {victim} \(any\) left")
        wait_until(lambda: progress(db, run_id)["status"] == "done", 90, "run done")
        # the run may end before the respawned child (a fresh interpreter) has joined
        wait_until(lambda: len(_live(db)) == 2, 30, "the respawned worker live")
        everyone = json.loads(locoman("workers", "--db", db, "--all", "--json").stdout)
        assert len(everyone) == 3 and sum(w["status"] == "live" for w in everyone) == 2
    finally:
        assert pool.stop() == 0, pool.stderr
        assert coord.stop() == 0, coord.stderr
    rows = invariants(db, run_id)
    assert len(rows) == 41 and progress(db, run_id)["iterations"] == 40
    jobs = read(
        db, lambda c: c.exec_driver_sql("SELECT status, count(*) FROM jobs GROUP BY status").all()
    )
    assert dict(jobs).keys() == {"done"}


def _live(db):
    out = locoman("workers", "--db", db, "--json")
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def _holder(db):
    rows = read(
        db,
        lambda c: c.exec_driver_sql(
            "SELECT worker FROM jobs WHERE status = 'leased' ORDER BY id LIMIT 1"
        ).all(),
    )
    return rows[0][0] if rows else None


def test_children_of_a_sigkilled_pool_stop(tmp_path):
    """SIGKILL the pool process itself: its children see they were orphaned, log it and
    exit instead of serving on (or retrying to connect) for ever."""
    pool = Proc("worker", "--count", "2", "--connect", free_local_endpoint(), "--solver", "instant")
    try:
        pool.wait_line(r"not reachable \(attempt 1\)")
        wait_until(lambda: len(_children(pool.p.pid)) >= 2, 30, "two pool children")
        children = _children(pool.p.pid)
        os.kill(pool.p.pid, signal.SIGKILL)
        pool.wait_line(r"its pool \(pid \d+\) is gone; stopping", timeout=30)
        wait_until(lambda: not any(_running(pid) for pid in children), 30, "children gone")
    finally:
        pool.stop()
        for pid in _children(pool.p.pid):
            os.kill(pid, signal.SIGKILL)


def _children(pid: int) -> list[int]:
    """The pids whose parent is ``pid`` (from /proc)."""
    out = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as f:
                    fields = f.read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(entry))
    return out


def _running(pid: int) -> bool:
    """Whether ``pid`` runs (a zombie does not count)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False
