"""The validator refuses the physical cheats, each made by tampering a valid solved file:
a box slammed onto the table while gripped, a robot moving at the end, a palm moment
outside its contact wrench cone, an integrated momentum drift of 10 %, one palm holding
the box in the air, and the hold of c_K at the last knot missing, too weak, on a foot the
goal mode lifts, or leaving the placed box unbalanced."""

from __future__ import annotations

import numpy as np
import pytest
from typer.testing import CliRunner

from locoman.common.modes import Mode
from locoman.workers.validate import validate
from locoman.workers.validate.kinematics import Scene

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def valid(lift_solution):
    sc, r = lift_solution
    assert r.converged and r.valid, r.failures
    return sc, r.trajectory


def _palm_frame(traj, sc, i, name):
    from locoman.common.robot import load_robot

    modes = tuple(Mode.parse(m, sc) for m in traj.modes)
    s = Scene(traj, sc, load_robot(), modes)
    _, Ra = s.interface_frame(name, i)
    st = modes[int(traj.mode_index[i])][name]
    zp = s.interface_frame(st.partner, i)[1][:, 2]
    return Ra, zp


def _loaded_palm_interval(traj, name):
    k = traj.interfaces.index(name)
    return int(np.argmax(np.linalg.norm(traj.wrenches[:, k, :3], axis=1))), k


def slam(sc, traj):
    """The gripped box still moves down and sideways at the last knot."""
    tw = np.array(traj.object_twist)
    tw[-1, :3] += [0.6, 0.0, -0.6]
    return traj.replace(object_twist=tw)


def robot_moving(sc, traj):
    """A joint still turns at 0.5 rad/s at the last knot."""
    v = np.array(traj.v)
    v[-1, 10] += 0.5
    return traj.replace(v=v)


def palm_moment(sc, traj, axis=0):
    """The most loaded palm carries 1 N·m more moment (about its own x) than its cone."""
    from locoman.common.contact_rules import torsion_limit

    i, k = _loaded_palm_interval(traj, "left_hand")
    Ra, zp = _palm_frame(traj, sc, i, "left_hand")
    w = np.array(traj.wrenches)
    fn = float(zp @ w[i, k, :3])
    hx, hy = sc.interface("left_hand").patch
    mu = sc.interface("box_left").friction
    limit = [hy * fn, hx * fn, torsion_limit((hx, hy), mu, fn)][axis]
    m = Ra.T @ w[i, k, 3:]
    m[axis] = limit + 1.0
    w[i, k, 3:] = Ra @ m
    return traj.replace(wrenches=w)


def drift(sc, traj):
    """A sole pushes 2 % of M·g harder over one interval than the motion's momentum shows."""
    from locoman.common.robot import load_robot

    w = np.array(traj.wrenches)
    i = traj.n_intervals // 2
    w[i, traj.interfaces.index("left_foot"), 2] += 0.02 * load_robot().mass * 9.81
    return traj.replace(wrenches=w)


def hold_missing(sc, traj):
    """The file does not record the hold of c_K."""
    return traj.replace(hold_wrenches=np.zeros((0, 6)), hold_points=np.zeros((0, 3)))


def hold_weak(sc, traj):
    """The hold's wrenches carry 10 % less than the resting robot weighs."""
    return traj.replace(hold_wrenches=0.9 * np.asarray(traj.hold_wrenches))


def foot_lifted_by_label(sc, traj):
    """c_K relabelled to lift the left foot while the hold still stands on it: the label
    trick a goal mode entered only at the last knot would otherwise let through."""
    text = list(traj.modes)
    text[-1] = text[-1].replace("left_foot=floor:stick", "left_foot=free")
    return traj.replace(modes=tuple(text))


def box_dropped_at_rest(sc, traj):
    """The tabletop carries 10 N less of the placed box at rest: the box is not held."""
    w = np.array(traj.hold_wrenches)
    w[traj.interfaces.index("box_bottom"), 2] -= 10.0
    return traj.replace(hold_wrenches=w)


TAMPERS = [
    (hold_missing, "hold"),
    (hold_weak, "hold_rnea_base"),
    (foot_lifted_by_label, "free_wrench"),
    (box_dropped_at_rest, "hold_object"),
    (slam, "goal_rest"),
    (robot_moving, "robot_rest"),
    (palm_moment, "center_of_pressure"),
    (lambda sc, t: palm_moment(sc, t, axis=2), "torsion"),
    (drift, "integrated_momentum"),
]


@pytest.mark.parametrize("tamper,check", TAMPERS, ids=[c for _, c in TAMPERS])
def test_tampered_file_is_refused_naming_the_check(valid, tamper, check, tmp_path):
    """Each tampered copy of a valid file exits 1 from ``locoman validate``, naming the check."""
    from locoman.coordinator.cli import app

    sc, traj = valid
    assert validate(traj, sc).valid
    bad = tamper(sc, traj)
    report = validate(bad, sc)
    assert not report.valid and check in report.failed_checks, report.failures
    path = tmp_path / "bad.npz"
    bad.save(path)
    out = CliRunner().invoke(app, ["validate", str(path)])
    assert out.exit_code == 1 and check in out.output


def test_one_palm_cannot_hold_the_box_in_the_air(valid):
    """Moving the right palm's whole load onto the left palm in the carry stage (same total
    wrench on box and robot, so every balance still holds) is refused by the palm's cone."""
    sc, traj = valid
    modes = [Mode.parse(m, sc) for m in traj.modes]
    carry = next(k for k, m in enumerate(modes[:-1]) if m["box_bottom"].free)
    kl, kr = traj.interfaces.index("left_hand"), traj.interfaces.index("right_hand")
    w, p = np.array(traj.wrenches), np.array(traj.contact_points)
    for i in np.flatnonzero(traj.mode_index == carry):
        fl, fr = w[i, kl], w[i, kr]
        moment = fl[3:] + fr[3:] + np.cross(p[i, kr] - p[i, kl], fr[:3])
        w[i, kl] = np.concatenate([fl[:3] + fr[:3], moment])
        w[i, kr] = 0.0
    text = list(traj.modes)
    text[carry] = text[carry].replace("right_hand=box_right:stick", "right_hand=free")
    bad = traj.replace(wrenches=w, modes=tuple(text))
    report = validate(bad, sc)
    assert not report.valid
    assert "friction_cone" in report.failed_checks, report.failures
    physics = {"integrated_momentum", "integrated_angular_momentum", "object_integrated_momentum"}
    assert not physics & set(report.failed_checks), report.failures  # only the cone catches it


def test_a_solved_lift_integrates_its_momentum_exactly(valid):
    """Problem (10)'s lift delivers between knots exactly the momentum of its motion:
    the integrated balances of robot and box are below 1e-6 of their weights (the
    validator allows 1 %)."""
    from locoman.common.robot import load_robot

    sc, traj = valid
    res = validate(traj, sc).residuals
    robot, box = load_robot().mass * 9.81, sc.box.mass * 9.81
    assert res["integrated_momentum"] < 1e-6 * robot
    assert res["integrated_angular_momentum"] < 1e-6 * robot * 0.3
    assert res["object_integrated_momentum"] < 1e-6 * box
    assert res["object_integrated_angular_momentum"] < 1e-6 * box * 0.3
