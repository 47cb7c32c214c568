"""The dense trajectory (common/dense.py) on a real, validated solve of the lift."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest

from locoman.common.dense import DenseTrajectory, densify, export_dense, sample_times
from locoman.common.errors import TrajectoryError
from locoman.common.modes import Mode
from locoman.common.robot import load_robot
from locoman.common.trajectory import FIELDS

RATE = 500.0


@pytest.fixture(scope="module")
def lift(lift_solution):
    """(trajectory, robot, its dense samples at 500 Hz) of the validated lift."""
    sc, result = lift_solution
    assert result.validated, result.failures
    robot = load_robot(sc.robot.locked_joints)
    traj = result.trajectory
    return traj, robot, densify(traj, robot, sample_times(traj, RATE), rate=RATE)


def test_knot_samples_are_the_knots_bit_for_bit(lift):
    """Sampled at t[i], q, v, h, the box pose and twist are the stored knots exactly,
    the wrenches interval i's (the hold of c_K at t_N)."""
    traj, robot, _ = lift
    d = densify(traj, robot)
    for name in ("q", "v", "h", "object_pose", "object_twist"):
        assert np.array_equal(getattr(d, name), getattr(traj, name)), name
    assert np.array_equal(d.wrenches[:-1], traj.wrenches)
    assert np.array_equal(d.contact_points[:-1], traj.contact_points)
    assert np.array_equal(d.wrenches[-1], traj.hold_wrenches)
    assert np.array_equal(d.stage, [*traj.mode_index, traj.n_stages])


def test_the_grid_has_floor_t_rate_plus_one_samples_and_ends_at_t_n(lift):
    """500 Hz: ⌊T·500⌋ + 1 samples 2 ms apart from t_0, then t_N itself when the grid
    misses it."""
    traj, _, d = lift
    duration = float(traj.t[-1] - traj.t[0])
    on_grid = math.floor(duration * RATE) + 1
    assert len(d.t) == on_grid + (1 if (on_grid - 1) / RATE < duration - 1e-9 else 0)
    assert d.t[0] == traj.t[0] and d.t[-1] == traj.t[-1]
    assert np.allclose(np.diff(d.t[:on_grid]), 1 / RATE, rtol=0, atol=1e-12)
    assert d.rate == RATE and len(d.t) == len(d.q) == len(d.tau) == len(d.wrenches)


def test_a_rate_that_puts_t_n_on_the_grid_adds_no_extra_sample(lift):
    """With T·rate whole (rate = 100/T) the grid has exactly 101 samples, the last t_N."""
    traj, _, _ = lift
    duration = float(traj.t[-1] - traj.t[0])
    t = sample_times(traj, 100 / duration)
    assert len(t) == 101 and t[-1] == traj.t[-1] and t[0] == traj.t[0]


def test_common_dense_imports_no_casadi():
    """``import locoman.common.dense`` (pinocchio + numpy) loads neither CasADi nor workers."""
    code = (
        "import sys, locoman.common.dense; "
        "print([m for m in ('casadi', 'locoman.workers') if m in sys.modules])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and out.stdout.strip() == "[]", (out.stdout, out.stderr)


def test_between_knots_q_moves_at_v_next_the_rate_it_reports(lift):
    """Inside interval i the configuration's rate (pin.difference over a 2 ms step) is
    v_{i+1}, the reported v, and the box's body twist ν_{i+1}; v̇ is a_i; approaching
    t_{i+1} reaches knot i+1 within the validator's integration tolerance (1e-6)."""
    traj, robot, d = lift
    model = robot.model
    inside = 0
    for s in range(len(d.t) - 2):
        i = int(np.searchsorted(traj.t, d.t[s], side="right") - 1)
        if d.t[s] == traj.t[i] or d.t[s + 1] >= traj.t[i + 1]:
            continue  # a knot, or a step that crosses one
        inside += 1
        step = d.t[s + 1] - d.t[s]
        rate = pin.difference(model, d.q[s], d.q[s + 1]) / step
        assert np.allclose(rate, traj.v[i + 1], rtol=0, atol=1e-7), s
        assert np.array_equal(d.v[s], traj.v[i + 1]) and np.array_equal(d.v[s + 1], d.v[s])
        assert np.array_equal(d.a[s], (traj.v[i + 1] - traj.v[i]) / traj.dt[i])
        M0, M1 = (pin.XYZQUATToSE3(d.object_pose[k]) for k in (s, s + 1))
        nu = pin.log6(M0.inverse() * M1).vector / step
        assert np.allclose(nu, traj.object_twist[i + 1], rtol=0, atol=1e-7), s
        assert np.array_equal(d.object_twist[s], traj.object_twist[i + 1])
    assert inside > len(d.t) // 2
    late = densify(traj, robot, traj.t[1:] - 1e-12)
    for i in range(traj.n_intervals):
        gap = pin.difference(model, late.q[i], traj.q[i + 1])
        assert np.max(np.abs(gap)) < 1e-6, i
        assert np.allclose(late.object_pose[i, :3], traj.object_pose[i + 1, :3], atol=1e-6)
        assert np.allclose(late.h[i], traj.h[i + 1], rtol=0, atol=1e-9)


def test_the_dense_file_is_what_the_tracking_controller_follows(lift):
    """At 500 Hz, q, v and the joint torques equal the MuJoCo controller's reference and
    feedforward (``workers.simulate.controller.reference``) away from the knots."""
    from locoman.workers.simulate.controller import reference

    traj, robot, d = lift
    ref = reference(traj, robot, 1 / RATE, settle=0.0)
    compared = 0
    for s, t in enumerate(d.t):
        r = int(np.argmin(np.abs(ref.t - t)))
        if abs(ref.t[r] - t) > 1e-9 or np.min(np.abs(traj.t - t)) < 1e-9:
            continue  # another grid point, or a knot the two grids may put on either side
        compared += 1
        assert np.allclose(d.q[s], ref.q[r], rtol=0, atol=1e-12), s
        assert np.array_equal(d.v[s], ref.v[r]) and np.array_equal(d.tau[s], ref.tau[r, 6:])
    assert compared > len(d.t) - traj.n_intervals - 3


def test_contact_flags_follow_the_modes_and_free_interfaces_carry_nothing(lift):
    """``contact[s, k]`` is interface k's state in the sample's stage; a free interface's
    wrench is zero."""
    traj, _, d = lift
    sc = traj.scenario_obj()
    modes = [Mode.parse(text, sc) for text in traj.modes]
    for s, k in enumerate(d.stage):
        expected = [not modes[k][n].free for n in traj.interfaces]
        assert d.contact[s].tolist() == expected, s
        assert not np.any(d.wrenches[s][~d.contact[s]]), s
    assert d.stage[-1] == traj.n_stages and d.contact[-1].tolist() == [
        not modes[-1][n].free for n in traj.interfaces
    ]


def test_csv_has_a_header_of_names_and_round_trips(lift, tmp_path):
    """The .csv's first line names every column (``q_<joint>``, ``tau_<joint>``,
    ``<interface>_fz``, …) and its rows read back to the same numbers exactly."""
    traj, robot, _ = lift
    path = tmp_path / "lift.csv"
    d = export_dense(traj, path, RATE)
    header = path.read_text().splitlines()[0].split(",")
    names, table = d.columns()
    assert header == names and len(set(names)) == len(names)
    for joint in robot.joint_names:
        assert {f"q_{joint}", f"v_{joint}", f"a_{joint}", f"tau_{joint}"} <= set(header)
    for iface in traj.interfaces:
        assert {f"{iface}_contact", f"{iface}_fz", f"{iface}_mz", f"{iface}_px"} <= set(header)
    rows = np.loadtxt(path, delimiter=",", skiprows=1)
    assert rows.shape == (len(d.t), len(names)) and np.array_equal(rows, table)
    col = {n: j for j, n in enumerate(names)}
    joint = robot.joint_names[3]
    assert np.array_equal(rows[:, col[f"tau_{joint}"]], d.tau[:, 3])
    assert np.array_equal(rows[:, col["box_qw"]], d.object_pose[:, 6])


def test_npz_holds_every_attribute_as_plain_arrays(lift, tmp_path):
    """The dense .npz has one key per ``DenseTrajectory`` field, readable without pickle,
    joint and interface names as text; it is no trajectory-contract file."""
    traj, _, _ = lift
    path = tmp_path / "lift.npz"
    d = export_dense(traj, path, RATE)
    with np.load(path, allow_pickle=False) as npz:
        assert set(npz.files) == set(DenseTrajectory.__dataclass_fields__)
        assert tuple(npz["joint_names"]) == traj.joint_names
        assert tuple(npz["interfaces"]) == traj.interfaces and npz["joint_names"].dtype.kind == "U"
        assert np.array_equal(npz["tau"], d.tau) and npz["wrenches"].shape[1:] == (5, 6)
        assert float(npz["rate"]) == RATE
    assert set(FIELDS) - set(DenseTrajectory.__dataclass_fields__)  # e.g. durations, scenario


@pytest.mark.parametrize("rate", [0.0, -5.0, math.nan, math.inf, 1e12])
def test_a_bad_rate_is_refused_naming_it(lift, rate):
    """A rate that is not positive and finite, or too many samples, raises
    TrajectoryError with the rate in the message."""
    traj, _, _ = lift
    with pytest.raises(TrajectoryError, match=r"rate .* Hz"):
        sample_times(traj, rate)


def test_sample_times_before_t0_or_decreasing_are_refused(lift):
    """densify refuses times before t_0 and times that decrease."""
    traj, robot, _ = lift
    for times in ([-0.1, 0.0], [0.2, 0.1]):
        with pytest.raises(TrajectoryError, match="sample times"):
            densify(traj, robot, np.array(times))


def test_an_unknown_suffix_is_refused(lift, tmp_path):
    """export_dense to a .txt raises TrajectoryError listing .npz and .csv."""
    traj, _, _ = lift
    with pytest.raises(TrajectoryError, match=r"\.npz, \.csv"):
        export_dense(traj, tmp_path / "x.txt", RATE)
