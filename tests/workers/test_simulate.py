"""MuJoCo rollouts of solved plans: the verdict names what failed and when, the simulated
motion is a trajectory file of the contract, tampered plans fail the criterion they
break, and bad input exits 2 with one line."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from typer.testing import CliRunner

from locoman.common.modes import Mode
from locoman.common.robot import load_robot
from locoman.common.trajectory import Trajectory
from locoman.workers.simulate import simulate
from locoman.workers.simulate.verdict import CRITERIA

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def lift(lift_solution):
    sc, r = lift_solution
    assert r.validated, r.failures
    return r.trajectory


@pytest.fixture(scope="module")
def lift_sim(lift):
    return simulate(lift)


def test_verdict_lists_every_criterion_and_the_earliest_failure(lift_sim):
    """The verdict judges every criterion; the first failure is the one that began first."""
    v = lift_sim.verdict
    assert tuple(v.held) == CRITERIA and tuple(v.began) == CRITERIA
    assert v.executed == all(v.held.values())
    failing = [c for c in CRITERIA if not v.held[c]]
    if failing:
        assert v.first_failure in failing
        assert v.began[v.first_failure] == min(v.began[c] for c in failing)
    assert all(np.isfinite(x) for x in vars(v.figures).values())


def test_simulated_motion_is_a_trajectory_file(lift, lift_sim, tmp_path):
    """The rollout saves as a trajectory file that loads back, spans the plan plus the
    settle and keeps the plan's modes and interfaces."""
    path = tmp_path / "sim.npz"
    lift_sim.trajectory.save(path)
    back = Trajectory.load(path)
    assert back.interfaces == lift.interfaces and back.modes == lift.modes
    assert back.t[-1] == pytest.approx(lift.t[-1] + 1.0, abs=0.011)
    assert np.all(np.diff(back.t) > 0)


def test_robot_stands_on_its_soles_in_the_lift(lift_sim):
    """Tracking the validated lift keeps the robot on its soles: it stands at the end and
    no other link touches the floor."""
    held = lift_sim.verdict.held
    assert held["robot_stands"] and held["floor_contacts"], lift_sim.verdict.to_dict()


def rising(traj: Trajectory) -> Trajectory:
    """From mid-plan the robot's momentum gains 10 % of M·g·dt per interval upward beyond
    what its wrenches deliver, and its base climbs accordingly (q, v and h consistent)."""
    mass = load_robot().mass
    q, v, h = np.array(traj.q), np.array(traj.v), np.array(traj.h)
    dv, dz = 0.0, 0.0
    for i in range(traj.n_intervals // 2, traj.n_intervals):
        dv += 0.10 * 9.81 * traj.dt[i]
        dz += dv * traj.dt[i]
        R = pin.Quaternion(q[i + 1, 6], *q[i + 1, 3:6]).toRotationMatrix()
        q[i + 1, 2] += dz
        v[i + 1, :3] += R.T @ np.array([0.0, 0.0, dv])
        h[i + 1, 2] += mass * dv
    return traj.replace(q=q, v=v, h=h)


def test_drifting_momentum_does_not_execute(lift, lift_sim):
    """A plan whose robot rises on a phantom 10 % of its weight fails ``robot_stands``
    (the engine's robot stays on the floor), while the untampered lift stands."""
    assert lift_sim.verdict.held["robot_stands"]
    v = simulate(rising(lift)).verdict
    assert not v.executed and not v.held["robot_stands"], v.to_dict()


def one_palm(traj: Trajectory) -> Trajectory:
    """From the first stage that holds the box in the air, the right palm lets go: its
    arm swings 0.4 rad outwards and its wrench moves onto the left palm."""
    sc = traj.scenario_obj()
    modes = [Mode.parse(m, sc) for m in traj.modes]
    carry = next(k for k, m in enumerate(modes) if m["box_bottom"].free)
    kl, kr = traj.interfaces.index("left_hand"), traj.interfaces.index("right_hand")
    joint = load_robot().joint_names.index("right_shoulder_roll_joint")
    q, w, p = np.array(traj.q), np.array(traj.wrenches), np.array(traj.contact_points)
    start = int(np.flatnonzero(traj.mode_index == carry)[0])
    q[start + 1 :, 7 + joint] -= 0.4
    for i in range(start, traj.n_intervals):
        fl, fr = w[i, kl], w[i, kr]
        w[i, kl] = np.concatenate(
            [fl[:3] + fr[:3], fl[3:] + fr[3:] + np.cross(p[i, kr] - p[i, kl], fr[:3])]
        )
        w[i, kr] = 0.0
    text = [m.replace("right_hand=box_right:stick", "right_hand=free") for m in traj.modes]
    return traj.replace(q=q, wrenches=w, modes=tuple(text[:carry]) + tuple(text[carry:]))


def _box_peak(sim) -> float:
    return float(np.max(sim.trajectory.object_pose[:, 2]))


def test_one_palm_cannot_lift_the_box(lift, lift_sim):
    """With one palm alone on it the box is not lifted: it stays below the height the
    two-handed lift reaches in the engine, and the rollout does not place it."""
    sim = simulate(one_palm(lift))
    assert not sim.verdict.executed and not sim.verdict.held["box_on_table"]
    assert _box_peak(sim) < _box_peak(lift_sim) - 0.2, (_box_peak(sim), _box_peak(lift_sim))


def test_cli_simulates_a_file_and_writes_the_motion(lift_file, tmp_path):
    """``locoman simulate FILE --out SIM.npz --json`` prints a verdict with figures and
    writes a trajectory that ``locoman validate`` reads (exit 0 or 1, never 2)."""
    import json

    from locoman.coordinator.cli import app

    out = tmp_path / "sim.npz"
    r = CliRunner().invoke(app, ["simulate", str(lift_file), "--out", str(out), "--json"])
    assert r.exit_code in (0, 1), r.output
    doc = json.loads(r.stdout)
    assert set(doc["criteria"]) == set(CRITERIA) and "base_position_error" in doc["figures"]
    assert (doc["exit"] if "exit" in doc else r.exit_code) == (0 if doc["executed"] else 1)
    v = CliRunner().invoke(app, ["validate", str(out)])
    assert v.exit_code in (0, 1), v.output


@pytest.mark.parametrize(
    "args,needle",
    [
        (["simulate", "/nonexistent/plan.npz"], "plan.npz"),
        (["simulate", "123456", "--db", "{tmp}/none.db"], "123456"),
        (["simulate", "notanid"], "notanid"),
    ],
)
def test_cli_bad_target_exits_2_with_one_line(args, needle, tmp_path):
    """A missing file, an unknown solution id or a malformed id exits 2 with one line."""
    from locoman.coordinator.cli import app
    from locoman.coordinator.store.db import open_store

    open_store(tmp_path / "none.db").dispose()  # an empty database of this schema
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    r = CliRunner().invoke(app, args)
    assert r.exit_code == 2, r.output
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and needle in lines[0], r.stderr


def test_cli_refuses_a_corrupt_file(tmp_path):
    """A file that is not a trajectory exits 2 with one line naming it."""
    from locoman.coordinator.cli import app

    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip archive")
    r = CliRunner().invoke(app, ["simulate", str(bad)])
    assert r.exit_code == 2 and "bad.npz" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_whole_body_qp_stays_inside_the_torque_margin(lift):
    """The experimental whole-body QP never commands more than 95 % of an effort limit."""
    from locoman.workers.simulate.rollout import run_steps, scene_model
    from locoman.workers.simulate.wbc import TORQUE_MARGIN

    steps = run_steps(scene_model(lift.scenario), lift, 0.2, 10, controller="wbc")
    assert steps.torque_ratio.max() <= TORQUE_MARGIN + 1e-6
    assert not steps.saturated.any()


def test_cli_unknown_controller_exits_2(lift_file):
    """``--controller`` other than pd or wbc exits 2 with one line naming the valid ones."""
    from locoman.coordinator.cli import app

    r = CliRunner().invoke(app, ["simulate", str(lift_file), "--controller", "mpc"])
    assert r.exit_code == 2 and "pd, wbc" in r.stderr and len(r.stderr.strip().splitlines()) == 1
