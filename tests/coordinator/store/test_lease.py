"""The database lease: one holder, refusal naming it, stale takeover, takeover from a dead
holder of this host, the write fence."""

from __future__ import annotations

import logging
import os
import subprocess
import sys

import pytest
from sqlalchemy import update

from locoman.common.errors import LeaseError
from locoman.coordinator import store
from locoman.coordinator.store import lease


def test_second_acquire_is_refused_naming_the_holder(engine):
    """While the lease is live, acquire raises LeaseError with the holder's id, host and pid."""
    first = lease.acquire(engine, "locoman coordinator", 15.0, "tcp/127.0.0.1:1", "c")
    with pytest.raises(LeaseError) as info:
        lease.acquire(engine, "locoman run")
    text = str(info.value)
    assert first.holder in text and f"pid {os.getpid()}" in text and "tcp/127.0.0.1:1" in text


def test_released_lease_is_free_at_once(engine):
    """After release the next coordinator takes the lease without waiting."""
    first = lease.acquire(engine, "a")
    first.release({"bad_messages": 3})
    second = lease.acquire(engine, "b")
    with engine.begin() as conn:
        row = lease.read(conn)
    assert row["holder"] == second.holder and row["released_at"] is None


def test_stale_lease_is_taken_over_and_logged_and_fences_the_old_holder(engine, caplog):
    """A lease without heartbeat for its stale_after_s is taken over (logged); the old
    holder's next heartbeat and its next write transaction raise LeaseError."""
    old = lease.acquire(engine, "old", stale_after_s=5.0)
    with engine.begin() as conn:
        conn.execute(
            update(store.schema.lease).values(heartbeat_at=lease.read(conn)["heartbeat_at"] - 6)
        )
    with caplog.at_level(logging.WARNING, logger="locoman.lease"):
        new = lease.acquire(engine, "new")
    assert f"took over the stale lease of coordinator {old.holder}" in caplog.text
    with pytest.raises(LeaseError, match=new.holder):
        old.heartbeat(force=True)
    with pytest.raises(LeaseError):
        with old.begin() as conn:
            store.update_run(conn, 1, status="done")
    with new.begin() as conn:  # the holder's own writes go through
        assert lease.read(conn)["holder"] == new.holder


def test_heartbeat_keeps_the_lease_and_stores_counters(engine):
    """A heartbeat moves heartbeat_at forward and stores the counters shown by `status`."""
    held = lease.acquire(engine, "c", stale_after_s=5.0)
    with engine.begin() as conn:
        t0 = lease.read(conn)["heartbeat_at"]
    assert held.heartbeat({"bad_messages": 7}, force=True)
    with engine.begin() as conn:
        row = lease.read(conn)
    assert row["heartbeat_at"] >= t0 and '"bad_messages": 7' in row["counters"]
    assert lease.is_live(row) and not lease.is_live(row, now=row["heartbeat_at"] + 6)


def _gone_pid() -> int:
    """The pid of a process of this host that ran and was reaped."""
    gone = subprocess.Popen([sys.executable, "-c", "pass"])
    gone.wait()
    return gone.pid


def test_fresh_lease_of_a_dead_local_holder_is_taken_at_once(engine, caplog):
    """A lease heartbeating just now but naming a pid of this host that no longer runs is
    not live and is taken over at once, logged with that pid."""
    old = lease.acquire(engine, "old", stale_after_s=3600.0)
    pid = _gone_pid()
    with engine.begin() as conn:
        conn.execute(update(store.schema.lease).values(pid=pid))
        assert not lease.is_live(lease.read(conn))
    with caplog.at_level(logging.WARNING, logger="locoman.lease"):
        new = lease.acquire(engine, "new")
    assert f"took over the lease of coordinator {old.holder}" in caplog.text
    assert f"pid {pid} no longer runs on this host" in caplog.text
    with engine.begin() as conn:
        assert lease.read(conn)["holder"] == new.holder


def test_fresh_lease_of_a_holder_on_another_host_is_waited_out(engine):
    """The same dead pid under another host name: the lease stays live until stale."""
    lease.acquire(engine, "old", stale_after_s=3600.0)
    with engine.begin() as conn:
        conn.execute(update(store.schema.lease).values(pid=_gone_pid(), host="elsewhere"))
        assert lease.is_live(lease.read(conn))
    with pytest.raises(LeaseError, match="host elsewhere"):
        lease.acquire(engine, "new")


def test_a_holder_whose_connection_stayed_open_is_fenced_after_a_takeover(engine):
    """The holder keeps its connection between transactions; once another coordinator
    took the stale lease over, the old holder's next transaction on that connection
    raises LeaseError before writing, and release closes the connection."""
    old = lease.acquire(engine, "old", stale_after_s=5.0)
    with old.begin() as conn:  # opens the connection the holder keeps
        store.update_run(conn, 1, status="done")
    kept = old._conn
    assert kept is not None and not kept.closed
    with engine.begin() as conn:
        conn.execute(
            update(store.schema.lease).values(heartbeat_at=lease.read(conn)["heartbeat_at"] - 6)
        )
    new = lease.acquire(engine, "new")
    with pytest.raises(LeaseError, match=new.holder):
        with old.begin() as conn:
            store.update_run(conn, 1, status="failed")
    assert kept.closed and old._conn is None
    with new.begin() as conn:
        assert lease.read(conn)["holder"] == new.holder
    new.release()
    assert new._conn is None
