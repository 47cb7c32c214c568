"""``locoman export``: the knot file, the dense .npz/.csv at --rate, and its bad input."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from locoman.common.families import family
from locoman.common.modes import Prefix
from locoman.common.trajectory import Trajectory
from locoman.coordinator import reports, store
from locoman.coordinator.store.columns import solution_columns
from locoman.workers.scenarios import w_jerk
from tests.common.test_modes import LIFT
from tests.coordinator.conftest import new_run

LOCOMAN = str(Path(sys.executable).with_name("locoman"))


def _run(*args):
    return subprocess.run([LOCOMAN, *args], capture_output=True, text=True, timeout=120)


@pytest.fixture(scope="module")
def stored(lift_solution, tmp_path_factory):
    """(database path, solution id, trajectory) of the validated lift, stored as a
    solution row of a run (``store.insert_solution``, labelled with its own family)."""
    sc, result = lift_solution
    assert result.validated, result.failures
    traj = result.trajectory
    db = tmp_path_factory.mktemp("export") / "x.db"
    engine = store.open_store(db)
    try:
        run = new_run(engine, iterations=5)
        prefix = Prefix.parse(";".join(LIFT), sc)
        with engine.begin() as conn:
            job = run.choose(conn)
            to = store.insert_job(conn, run.run_id, job.node_id, "to", prefix.format())
            store.insert_solution(
                conn,
                run_id=run.run_id,
                node_id=job.node_id,
                job_id=to.id,
                family=family(prefix, sc, traj),
                **solution_columns(result.with_j_to(w_jerk(sc))),
            )
            (sid,) = [r["id"] for r in reports.list_solutions(conn, run.run_id)]
    finally:
        engine.dispose()
    return db, sid, traj


def _samples(traj: Trajectory, rate: float) -> int:
    duration = float(traj.t[-1] - traj.t[0])
    on_grid = math.floor(duration * rate) + 1
    return on_grid + (1 if (on_grid - 1) / rate < duration - 1e-9 else 0)


def test_export_without_rate_writes_the_contract_file(stored, tmp_path):
    """`export ID OUT.npz` writes the knot file of the contract: it loads as the stored
    trajectory, field for field."""
    db, sid, traj = stored
    out = _run("export", str(sid), str(tmp_path / "best.npz"), "--db", str(db))
    assert out.returncode == 0, out.stderr
    assert Trajectory.load(tmp_path / "best.npz") == traj
    assert out.stdout.startswith(f"wrote {tmp_path / 'best.npz'} (contact_points, durations")


def test_export_at_500_hz_writes_a_csv_with_joint_names(stored, tmp_path):
    """`export ID OUT.csv --rate 500` writes ⌊T·500⌋ + 1 rows (and t_N), a header naming
    every joint, and starts at knot 0 and ends at knot N."""
    db, sid, traj = stored
    path = tmp_path / "best.csv"
    out = _run("export", str(sid), str(path), "--rate", "500", "--db", str(db), "--json")
    assert out.returncode == 0, out.stderr
    summary = json.loads(out.stdout)
    header = path.read_text().splitlines()[0].split(",")
    assert summary["samples"] == _samples(traj, 500.0) and summary["keys"] == header
    for joint in traj.joint_names:
        assert f"q_{joint}" in header and f"tau_{joint}" in header
    rows = np.loadtxt(path, delimiter=",", skiprows=1)
    assert rows.shape[0] == summary["samples"]
    q = [header.index(c) for c in ("base_x", "base_qw", f"q_{traj.joint_names[-1]}")]
    assert np.array_equal(rows[0, q], traj.q[0, [0, 6, -1]])
    assert np.array_equal(rows[-1, q], traj.q[-1, [0, 6, -1]])
    assert rows[-1, 0] == traj.t[-1]


def test_export_from_a_file_writes_the_dense_npz(stored, tmp_path):
    """`export FILE.npz OUT.npz --rate 200` reads a trajectory file and writes the dense
    arrays: torques per joint, wrenches per interface, the names as text."""
    _, _, traj = stored
    src = tmp_path / "lift.npz"
    traj.save(src)
    out = _run("export", str(src), str(tmp_path / "dense.npz"), "--rate", "200")
    assert out.returncode == 0, out.stderr
    with np.load(tmp_path / "dense.npz", allow_pickle=False) as npz:
        n = _samples(traj, 200.0)
        assert npz["tau"].shape == (n, len(traj.joint_names))
        assert npz["wrenches"].shape == (n, len(traj.interfaces), 6)
        assert tuple(npz["joint_names"]) == traj.joint_names and float(npz["rate"]) == 200.0


def test_export_to_csv_without_rate_has_one_row_per_knot(stored, tmp_path):
    """`export ID OUT.csv` (no --rate) writes one row per knot, at the knot times."""
    db, sid, traj = stored
    path = tmp_path / "knots.csv"
    assert _run("export", str(sid), str(path), "--db", str(db)).returncode == 0
    rows = np.loadtxt(path, delimiter=",", skiprows=1)
    assert np.array_equal(rows[:, 0], traj.t)


BAD = {
    "suffix": (["{sid}", "{tmp}/x.txt"], ".npz, .csv"),
    "no suffix": (["{sid}", "{tmp}/x"], ".npz, .csv"),
    "rate 0": (["{sid}", "{tmp}/x.csv", "--rate", "0"], "--rate 0"),
    "rate negative": (["{sid}", "{tmp}/x.csv", "--rate", "-5"], "--rate -5"),
    "rate nan": (["{sid}", "{tmp}/x.csv", "--rate", "nan"], "--rate nan"),
    "rate too high": (["{sid}", "{tmp}/x.csv", "--rate", "1e12"], "at most"),
    "unknown id": (["999", "{tmp}/x.csv", "--rate", "500"], "999"),
    "not an id": (["best", "{tmp}/x.csv"], "best"),
    "missing file": (["{tmp}/none.npz", "{tmp}/x.csv"], "none.npz"),
    "missing dir": (["{sid}", "/nonexistent/d/x.csv", "--rate", "500"], "/nonexistent/d"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_input_is_one_line_exit_2_and_writes_nothing(stored, tmp_path, case):
    """A bad suffix, rate, id or source exits 2 with one `error:` line naming it and
    writes no file."""
    db, sid, _ = stored
    args, named = BAD[case]
    out = _run("export", *[a.format(sid=sid, tmp=tmp_path) for a in args], "--db", str(db))
    assert out.returncode == 2, (out.stdout, out.stderr)
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and named in lines[0], out.stderr
    assert out.stdout == "" and list(tmp_path.iterdir()) == []


def test_the_cli_starts_without_pinocchio_or_casadi():
    """Importing the CLI imports neither pinocchio, CasADi nor common.dense (loaded when
    a dense file is written)."""
    code = (
        "import sys, locoman.coordinator.cli; "
        "print([m for m in ('pinocchio', 'casadi', 'locoman.common.dense') if m in sys.modules])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and out.stdout.strip() == "[]", (out.stdout, out.stderr)
