"""Readers need no write access: status/solutions/workers/query/export on a read-only mount."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from locoman.common.transport import free_local_endpoint
from locoman.coordinator.queue.runner import run_embedded
from tests.e2e.cluster import Proc

LOCOMAN = str(Path(sys.executable).with_name("locoman"))

pytestmark = pytest.mark.skipif(
    os.geteuid() != 0, reason="needs root to bind-mount a read-only copy of the DB directory"
)


def _run(*args):
    return subprocess.run([LOCOMAN, *args], capture_output=True, text=True, timeout=60)


@pytest.fixture
def readonly(tmp_path):
    """(writable dir with a finished run's DB, the same dir mounted read-only)."""
    rw, ro = tmp_path / "rw", tmp_path / "ro"
    rw.mkdir()
    ro.mkdir()
    run_embedded(
        "scenario1",
        iterations=6,
        workers=1,
        db=rw / "r.db",
        solver="instant",
        timeout_s=60,
        search={"rules": "paper"},  # solutions within 6 expansions
    )
    mount = subprocess.run(
        f"mount --bind {rw} {ro} && mount -o remount,ro,bind {ro}",
        shell=True,
        capture_output=True,
        text=True,
    )
    if mount.returncode != 0:
        pytest.skip(f"cannot bind-mount read-only here: {mount.stderr.strip()}")
    try:
        yield rw, ro
    finally:
        subprocess.run(["umount", str(ro)], check=False)


def _reads(db: Path, out_dir: Path) -> None:
    for args in (
        ["status", "--db", str(db)],
        ["status", "1", "--db", str(db), "--json"],
        ["solutions", "1", "--db", str(db), "--json"],
        ["workers", "--all", "--db", str(db)],
        ["query", "SELECT count(*) FROM nodes", "--db", str(db), "--json"],
    ):
        out = _run(*args)
        assert out.returncode == 0, (args, out.stderr)
    sols = json.loads(_run("solutions", "1", "--db", str(db), "--json").stdout)
    best = next(s for s in sols if s["has_trajectory"])
    out = _run("export", str(best["id"]), str(out_dir / "best.npz"), "--db", str(db))
    assert out.returncode == 0, out.stderr


def test_readers_work_on_a_read_only_directory(readonly, tmp_path):
    """A cleanly closed database in a directory nobody can write is read (immutable)."""
    rw, ro = readonly
    assert not os.access(ro, os.W_OK) and not (ro / "r.db-wal").exists()
    before = hashlib.sha256((rw / "r.db").read_bytes()).hexdigest()
    _reads(ro / "r.db", tmp_path)
    assert hashlib.sha256((rw / "r.db").read_bytes()).hexdigest() == before


def test_readers_see_a_live_coordinator_through_a_read_only_directory(readonly, tmp_path):
    """With a coordinator writing (WAL files present) readers in a read-only directory see
    the live lease and the runs (mode=ro over the existing -wal/-shm)."""
    rw, ro = readonly
    coord = Proc("coordinator", "--db", str(rw / "r.db"), "--listen", free_local_endpoint())
    try:
        coord.wait_line(r"coordinator \w+: db ")
        assert (ro / "r.db-wal").exists()
        out = _run("status", "--db", str(ro / "r.db"), "--json")
        assert out.returncode == 0, out.stderr
        status = json.loads(out.stdout)
        assert status["coordinator"]["live"] and status["coordinator"]["pid"] == coord.p.pid
        assert status["runs"][0]["status"] == "done"
    finally:
        assert coord.stop() == 0, coord.stderr
