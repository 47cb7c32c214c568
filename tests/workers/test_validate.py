"""The independent validator (workers/validate) on synthetic, physically consistent
trajectories and tampered copies, and the ``locoman validate`` command."""

from __future__ import annotations

import ast
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from locoman.common.geometry import object_surface
from locoman.common.robot import load_robot
from locoman.common.scenario_files import load_scenario
from locoman.common.trajectory import Trajectory
from locoman.workers.validate import TOLERANCES, validate

ROOT = Path(__file__).resolve().parents[2]
FEET = "left_foot=floor:stick,right_foot=floor:stick"
FREE_HANDS = "left_hand=free,right_hand=free"


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("scenario1")


def _standing(scenario, base_x: float = 0.0):
    """Standing G1 (base at x = base_x), its foot wrenches balancing RNEA's base rows."""
    robot = load_robot(scenario.robot.locked_joints)
    model, data = robot.model, robot.model.createData()
    q = np.array(robot.q_standing)
    q[0] = base_x
    g = pin.rnea(model, data, q, np.zeros(model.nv), np.zeros(model.nv))
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    jac = [
        pin.getFrameJacobian(model, data, model.getFrameId(f), lwa)
        for f in ("left_sole", "right_sole")
    ]
    w = np.linalg.lstsq(np.hstack([J.T[:6] for J in jac]), g[:6], rcond=None)[0]
    return robot, data, q, {"left_foot": w[:6], "right_foot": w[6:]}


def _trajectory(scenario, poses, twists, box_modes, dt, base_x=0.0, box_wrench=True):
    """Robot standing still; the box follows ``poses``/``twists`` (N+1); two stages."""
    robot, data, q, feet = _standing(scenario, base_x)
    n = len(poses) - 1
    modes = tuple(f"{FREE_HANDS},{FEET},box_bottom={b}" for b in box_modes)
    W = np.zeros((n, len(scenario.active), 6))
    P = np.zeros((n, len(scenario.active), 3))
    for k, name in enumerate(scenario.active):
        iface = scenario.interface(name)
        for i in range(n):
            if iface.body == "robot":
                P[i, k] = data.oMf[robot.model.getFrameId(iface.frame)].translation
            else:
                P[i, k] = object_surface(scenario, iface, poses[i])[0]
        if name in feet:
            W[:, k] = feet[name]
        if name == "box_bottom" and box_wrench:
            W[:, k, 2] = scenario.box.mass * 9.81
    half = n // 2
    hold_points = P[-1].copy()  # the hold of c_K at knot N: the last interval's split
    for k, name in enumerate(scenario.active):
        if scenario.interface(name).body == "object":
            hold_points[k] = object_surface(scenario, scenario.interface(name), poses[n])[0]
    return Trajectory(
        t=np.arange(n + 1) * dt,
        q=np.tile(q, (n + 1, 1)),
        v=np.zeros((n + 1, robot.nv)),
        h=np.zeros((n + 1, 6)),
        object_pose=np.asarray(poses),
        object_twist=np.asarray(twists),
        wrenches=W,
        contact_points=P,
        interfaces=scenario.active,
        mode_index=np.repeat([0, 1], [half, n - half]),
        modes=modes,
        durations=np.array([half * dt, (n - half) * dt]),
        scenario=scenario.text,
        hold_wrenches=W[-1].copy(),
        hold_points=hold_points,
    )


def resting(scenario, position, partner="tabletop", n=8, base_x=0.0):
    """G1 standing, the box resting at ``position`` on ``partner`` for two stages."""
    pose = np.array([*position, 0.0, 0.0, 0.0, 1.0])
    return _trajectory(
        scenario, [pose] * (n + 1), np.zeros((n + 1, 6)), [f"{partner}:stick"] * 3, 0.1, base_x
    )


def thrown(scenario, n=8, dt=0.05):
    """The box in flight (spinning about its z axis), landing on the tabletop at knot N;
    integrated with the validator's scheme: ν_{i+1} = ν_i + dt·acc_i, pose ⊕ dt ν_{i+1}."""
    g, omega = np.array([0.0, 0.0, -9.81]), np.array([0.0, 0.0, 1.0])
    poses, twists = [np.array([0, 0, 0, 0, 0, 0, 1.0])], [np.array([1.5, 0.0, 2.42, *omega])]
    for _ in range(n):
        M = pin.XYZQUATToSE3(poses[-1])
        lin = M.rotation.T @ g - np.cross(omega, twists[-1][:3])
        twists.append(twists[-1] + dt * np.concatenate([lin, np.zeros(3)]))
        poses.append(pin.SE3ToXYZQUAT(M * pin.exp6(pin.Motion(dt * twists[-1]))))
    target = np.array([0.75, 0.0, scenario.table.top + scenario.box.size[2] / 2])
    shift = target - poses[-1][:3]
    poses = [np.concatenate([p[:3] + shift, p[3:]]) for p in poses]
    return _trajectory(
        scenario,
        poses,
        twists,
        ["free"] * 2 + ["tabletop:stick"],
        dt,
        base_x=-0.4,
        box_wrench=False,
    )


@pytest.fixture(scope="module")
def on_table(scenario):
    return resting(scenario, (0.75, 0.0, scenario.table.top + 0.125))


def _col(traj, name):
    return traj.interfaces.index(name)


def test_resting_on_table_is_valid(on_table):
    """A standing robot with the box at rest in X_goal passes every check, residuals tiny."""
    report = validate(on_table)
    assert report.valid, report.failures
    assert set(report.residuals) == set(TOLERANCES)
    assert report.residuals["momentum_rate"] < 1e-9
    assert report.residuals["integrated_momentum"] < 1e-9
    assert report.residuals["collision"] > 0


def test_integrated_momentum_is_judged(on_table):
    """The integrated balance (h_{i+1} − h_i)/dt is judged at 1 % of M·g: a standing robot
    passes, the same file with h growing by twice the tolerance per second of one
    interval fails it."""
    report = validate(on_table)
    assert report.residuals["integrated_momentum"] < 1e-6
    tol = report.tolerances["integrated_momentum"]
    assert tol == pytest.approx(0.01 * 9.81 * report.tolerances["centroidal_momentum"] / 1e-6)
    h = np.array(on_table.h)
    h[3:, 0] += 2.0 * tol * on_table.dt[2]
    bad = validate(on_table.replace(h=h))
    assert "integrated_momentum" in bad.failed_checks


@pytest.mark.parametrize(("share", "fails"), [(0.005, False), (0.02, True)])
def test_a_phantom_push_of_two_percent_is_refused(on_table, share, fails):
    """A foot force raised by 2 % of M·g over one interval (momentum the motion does not
    have) fails integrated_momentum; 0.5 % stays within the 1 % tolerance."""
    weight = validate(on_table).tolerances["integrated_momentum"] / 0.01
    w = np.array(on_table.wrenches)
    w[2, _col(on_table, "left_foot"), 2] += share * weight
    report = validate(on_table.replace(wrenches=w))
    assert ("integrated_momentum" in report.failed_checks) is fails
    assert report.residuals["integrated_momentum"] == pytest.approx(share * weight, rel=1e-6)


def test_box_on_floor_fails_only_the_goal(scenario):
    """The initial scene (box on the floor) is physically valid but misses X_goal."""
    report = validate(resting(scenario, (0.30, 0.0, 0.125), partner="floor"))
    assert not report.valid
    assert {c for c in report.failed_checks} == {"goal_mode", "goal_surface", "goal_region"}


def test_thrown_box_landing_is_valid(scenario):
    """A ballistic, spinning box landing on the tabletop passes (Newton–Euler, SE(3) integration, landing)."""
    traj = thrown(scenario)
    report = validate(traj)
    assert report.valid, report.failures
    assert report.residuals["object_newton_euler"] < 1e-9
    assert report.residuals["integration_object"] < 1e-12


def test_thrown_box_too_fast_misses_goal(scenario):
    """Landing faster than the tabletop's friction can stop within the table fails goal_stopping."""
    traj = thrown(scenario)
    tw = np.array(traj.object_twist)
    tw[-1, 0] *= 3.0
    assert "goal_stopping" in validate(traj.replace(object_twist=tw)).failed_checks


def test_robot_cannot_lean_on_a_landed_box(scenario):
    """A goal mode that puts a palm on the landing (still sliding) box may not carry the
    resting robot with it: a hold wrench there fails hold_object."""
    traj = thrown(scenario)
    text = list(traj.modes)
    text[-1] = text[-1].replace("left_hand=free", "left_hand=box_left:stick")
    w = np.array(traj.hold_wrenches)
    w[traj.interfaces.index("left_hand"), 1] = 5.0
    bad = traj.replace(modes=tuple(text), hold_wrenches=w)
    assert "hold_object" in validate(bad).failed_checks
    assert "hold_object" not in validate(traj).failed_checks


def test_sole_moved_during_sticking_stage_fails(on_table):
    """Moving the robot (and its soles) 1 cm at one knot of a sticking stage breaks sticking."""
    q = np.array(on_table.q)
    q[3, 0] += 0.01
    report = validate(on_table.replace(q=q))
    assert "sticking_position" in report.failed_checks
    assert report.residuals["sticking_position"] == pytest.approx(0.01, abs=1e-9)


def test_contact_wrench_scaled_fails(on_table):
    """Doubling one foot wrench breaks the integrated momentum balance."""
    w = np.array(on_table.wrenches)
    w[2, _col(on_table, "left_foot")] *= 2.0
    failed = validate(on_table.replace(wrenches=w)).failed_checks
    assert "integrated_momentum" in failed


def test_non_unit_quaternion_fails(on_table):
    """A base quaternion of norm 1.01 fails quaternion_norm."""
    q = np.array(on_table.q)
    q[4, 3:7] *= 1.01
    assert "quaternion_norm" in validate(on_table.replace(q=q)).failed_checks


def test_wrench_on_free_interface_fails(on_table):
    """A 5 N force on the free left hand fails free_wrench."""
    w = np.array(on_table.wrenches)
    w[1, _col(on_table, "left_hand"), 0] = 5.0
    assert "free_wrench" in validate(on_table.replace(wrenches=w)).failed_checks


def test_joint_past_limit_fails(on_table):
    """A wrist yaw 0.05 rad past its upper limit fails joint_position."""
    robot = load_robot()
    j = robot.joint_names.index("left_wrist_yaw_joint")
    q = np.array(on_table.q)
    q[:, 7 + j] = robot.model.upperPositionLimit[7 + j] + 0.05
    report = validate(on_table.replace(q=q))
    assert "joint_position" in report.failed_checks
    assert report.residuals["joint_position"] == pytest.approx(0.05)


def test_penetration_fails(scenario):
    """The box on the floor through the robot's shins fails collision (minimum distance < 0)."""
    report = validate(resting(scenario, (0.10, 0.0, 0.125), partner="floor"))
    assert "collision" in report.failed_checks
    assert report.residuals["collision"] < -0.01


def test_a_leg_swung_through_the_stance_leg_fails_collision(on_table):
    """The left leg swung across the right one (hip roll -0.6 rad at one knot) fails
    collision, naming a left and a right leg sphere: the legs are a collision pair."""
    robot = load_robot()
    traj = on_table
    q = np.array(traj.q)
    j = 7 + robot.joint_names.index("left_hip_roll_joint")
    q[4, j] = -0.6
    report = validate(traj.replace(q=q))
    (line,) = [f for f in report.failures if f.startswith("collision")]
    legs = r"knot 4, left_(hip|thigh|shin|foot)_\d vs right_(hip|thigh|shin|foot)_\d"
    assert re.search(legs, line), line
    assert validate(traj).valid


def test_goal_missed_fails(scenario):
    """The box at rest on the tabletop but outside region_y fails goal_region only."""
    report = validate(resting(scenario, (0.75, 0.45, scenario.table.top + 0.125)))
    assert report.failed_checks == ("goal_region",)


def test_friction_cone_violation_fails(on_table):
    """A tangential foot force beyond μ f_n fails friction_cone."""
    w = np.array(on_table.wrenches)
    k = _col(on_table, "left_foot")
    w[0, k, 0] = 0.9 * w[0, k, 2]
    assert "friction_cone" in validate(on_table.replace(wrenches=w)).failed_checks


def test_validate_package_has_no_casadi_import():
    """No module of workers/validate imports CasADi (static check of the sources)."""
    for path in (ROOT / "workers" / "validate").glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = (
                [a.name for a in node.names]
                if isinstance(node, ast.Import)
                else [node.module or ""]
                if isinstance(node, ast.ImportFrom)
                else []
            )
            assert not any(n.split(".")[0] == "casadi" for n in names), path


def test_validating_does_not_load_casadi(tmp_path, on_table):
    """Importing workers.validate and validating a file leaves casadi out of sys.modules."""
    path = tmp_path / "traj.npz"
    on_table.save(path)
    code = (
        "import sys; from common.trajectory import Trajectory; from workers.validate import validate; "
        f"assert validate(Trajectory.load({str(path)!r})).valid; print('casadi' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False"


def _cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "coordinator", "validate", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )


def test_cli_exit_codes(tmp_path, on_table):
    """``locoman validate FILE --json`` exits 0 valid, 1 tampered, 2 garbage, with a JSON report."""
    good, bad, junk = tmp_path / "good.npz", tmp_path / "bad.npz", tmp_path / "junk.npz"
    on_table.save(good)
    w = np.array(on_table.wrenches)
    w[0, _col(on_table, "left_foot")] *= 2.0
    on_table.replace(wrenches=w).save(bad)
    junk.write_bytes(b"not a zip file")
    out = _cli(good, "--json")
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert doc["valid"] is True and doc["failures"] == []
    out = _cli(bad, "--json")
    assert out.returncode == 1, out.stderr
    failures = json.loads(out.stdout)["failures"]
    assert "integrated_momentum" in {line.split(":")[0] for line in failures}
    out = _cli(junk, "--json")
    assert out.returncode == 2 and "junk.npz" in out.stderr
