"""Helpers of the cluster tests: `locoman` processes whose stderr we can wait on, DB reads."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

from locoman.coordinator import reports, store

LOCOMAN = str(Path(sys.executable).with_name("locoman"))


class Proc:
    """A `locoman …` subprocess; its stderr lines are collected by a thread."""

    def __init__(self, *args: str, prefix: tuple[str, ...] = (), env: dict | None = None):
        self.args = [*prefix, LOCOMAN, *args]
        self.p = subprocess.Popen(
            self.args,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
            env={**os.environ, **(env or {})},
        )
        self.lines: list[str] = []
        self._cond = threading.Condition()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.p.stderr:
            with self._cond:
                self.lines.append(line.rstrip("\n"))
                self._cond.notify_all()

    @property
    def stderr(self) -> str:
        with self._cond:
            return "\n".join(self.lines)

    def wait_line(self, pattern: str, timeout: float = 30.0) -> str:
        """Block until a stderr line matches ``pattern``; fail if the process ends first."""
        rx = re.compile(pattern)
        deadline = time.monotonic() + timeout
        seen = 0
        with self._cond:
            while True:
                for line in self.lines[seen:]:
                    if rx.search(line):
                        return line
                seen = len(self.lines)
                left = deadline - time.monotonic()
                if left <= 0 or (self.p.poll() is not None and not self._reader.is_alive()):
                    raise AssertionError(f"no line matching {pattern!r} in:\n{self.stderr}")
                self._cond.wait(min(left, 0.2))

    def stop(self, sig: int = signal.SIGINT, timeout: float = 20.0) -> int:
        if self.p.poll() is None:
            self.p.send_signal(sig)
        try:
            return self.p.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.p.kill()
            return self.p.wait(timeout=5)

    def alive(self) -> bool:
        return self.p.poll() is None


def locoman(*args: str, timeout: float = 120.0, prefix: tuple[str, ...] = ()):
    return subprocess.run(
        [*prefix, LOCOMAN, *args], capture_output=True, text=True, timeout=timeout
    )


def need(ok: bool, why: str) -> None:
    """Skip when ``ok`` is false, but fail under CI (``CI=true``): CI runs as root on a
    machine where namespaces work, so a skip there would hide a test that never ran."""
    if ok:
        return
    import pytest

    if os.environ.get("CI", "").lower() == "true":
        pytest.fail(f"{why} (CI=true: this test must run in CI, not skip)", pytrace=False)
    pytest.skip(why)


def sh(*args: str) -> subprocess.CompletedProcess:
    """``args`` run to the end, output captured (never raises on a non-zero exit)."""
    return subprocess.run(args, capture_output=True, text=True, timeout=60)


def netns_pids(ns: str) -> list[int]:
    """The processes whose network namespace is ``ns`` (none if it does not exist)."""
    return [int(p) for p in sh("ip", "netns", "pids", ns).stdout.split()]


def kill_netns(ns: str, timeout: float = 10.0) -> list[int]:
    """SIGKILL every process in network namespace ``ns`` until none is left: its host's
    processes all die at once, none stops cleanly (the kernel still closes their
    sockets). Returns the pids found first."""
    first = pids = netns_pids(ns)
    deadline = time.monotonic() + timeout
    while pids:
        for pid in pids:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        if time.monotonic() > deadline:
            raise AssertionError(f"processes {pids} of namespace {ns} survived SIGKILL")
        time.sleep(0.05)
        pids = netns_pids(ns)
    return first


def read(db, fn):
    """``fn(conn)`` on a read-only connection."""
    engine = store.open_reader(db)
    try:
        with engine.connect() as conn:
            return fn(conn)
    finally:
        engine.dispose()


def progress(db, run_id: int) -> dict:
    return read(db, lambda conn: reports.progress(conn, run_id))


def wait_until(predicate, timeout: float = 60.0, what: str = "condition") -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"{what} not reached in time")
        time.sleep(0.1)


def lease_row(db) -> dict | None:
    from locoman.coordinator.store import lease

    def get(conn):
        try:
            return lease.read(conn)
        except Exception:  # the table does not exist yet
            return None

    try:
        return read(db, get)
    except Exception:  # no database yet
        return None


def invariants(db, run_id: int) -> list[dict]:
    """The tree invariants of a finished run: root visits = iterations, visits add up,
    nothing left queued or leased."""
    rows, run, active = read(
        db,
        lambda conn: (
            store.run_nodes(conn, run_id),
            store.get_run(conn, run_id),
            store.active_jobs(conn, run_id),
        ),
    )
    root = next(r for r in rows if r["parent_id"] is None)
    assert root["visits"] == run["iterations_done"]
    for r in rows:
        assert r["visits"] >= sum(k["visits"] for k in rows if k["parent_id"] == r["id"])
    assert active == []
    return rows
