"""The CLI's rough edges: a closed pipe, an option blamed on a file, hints without the
database given, waits that never end."""

from __future__ import annotations

import os
import subprocess
import time

from tests.coordinator.cli.test_cli_errors import LOCOMAN, _run, world  # noqa: F401

QUICK = {"LOCOMAN_NO_COORDINATOR_S": "1", "LOCOMAN_WATCH_EVERY": "0.2"}


def test_a_reader_that_leaves_gets_no_error_line(world):  # noqa: F811
    """``locoman solutions 1 | head`` when head has gone: nothing on stderr, exit 1."""
    p = subprocess.Popen(
        [LOCOMAN, "solutions", "1", "--db", str(world / "x.db")],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    p.stdout.close()  # before the command has written its first line
    err = p.stderr.read()
    assert p.wait(120) == 1 and err == "", err


def test_a_bad_option_value_names_the_option_not_the_file(world):  # noqa: F811
    """``--order bogus``: the one line names ``--order`` and the valid orders, no file."""
    out = _run(["run", "scenario1", "--order", "bogus", "--db", str(world / "x.db")])
    assert out.returncode == 2
    assert out.stderr == "error: --order: 'bogus'; valid: random, object, statics, stance\n"


def test_hints_carry_the_database_given(world):  # noqa: F811
    """A printed ``locoman show N`` hint keeps the ``--db`` of the command that printed it."""
    db = str(world / "x.db")
    out = _run(["solutions", "1", "--families", "--db", db])
    hints = [line for line in out.stdout.splitlines() if "locoman show" in line]
    assert out.returncode == 0 and hints
    assert all(line.endswith(f"--db {db}") for line in hints), hints


def test_status_watch_without_a_run_follows_every_run_until_no_coordinator(world):  # noqa: F811
    """``status --watch`` with a queued run and no coordinator: the lines again and again,
    then one error line naming the missing coordinator and how to start it (exit 2)."""
    db = str(world / "x.db")
    t0 = time.monotonic()
    out = _run(["status", "--watch", "--db", db], env=QUICK)
    assert out.returncode == 2 and time.monotonic() - t0 < 60
    assert out.stdout.count("run 1 scenario1 done") >= 3  # refreshed, not printed once
    assert out.stderr.startswith(f"error: no live coordinator holds {db} (open runs: 1)")
    assert f"locoman coordinator --db {db}" in out.stderr and out.stderr.count("\n") == 1


def test_submit_wait_without_a_coordinator_gives_up(tmp_path):
    """``submit --wait`` on a database no coordinator serves: an error after the wait
    (``LOCOMAN_NO_COORDINATOR_S``), not 'queued, elapsed 0.0 s' forever; the run stays."""
    db = str(tmp_path / "alone.db")
    out = _run(["submit", "scenario1", "--wait", "--db", db], env=QUICK)
    assert out.returncode == 2
    assert "(run 1 stays queued): start one with `locoman coordinator --db" in out.stderr
    status = _run(["status", "1", "--db", db, "--json"])
    assert '"status": "queued"' in status.stdout
    assert os.path.exists(db)
