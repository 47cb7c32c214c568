"""The validator's ``sliding_friction`` check on a hand-made box sliding on the tabletop
(``table_push``: box_bottom may slide): Coulomb's sliding friction passes, the same motion
made with friction along the slip or with a static-friction magnitude fails it alone."""

from __future__ import annotations

import numpy as np
import pytest

from locoman.common.scenario_files import load_scenario
from locoman.common.sliding import SLIP_EPS, sliding_residual, slip_velocity
from locoman.workers.validate import validate
from tests.workers.test_validate import _trajectory

G = 9.81


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("table_push")


def _next_speed(v: float, dt: float, c: float, mu: float) -> float:
    """ν_{i+1} of the box for friction −c μ m g v̂(ν_{i+1}) over dt (implicit, as the
    validator reads the slip from the knots): the root of ν + dt c μ g ν/√(ν² + ε²) − v."""

    def g(x):
        return x + dt * c * mu * G * x / np.hypot(x, SLIP_EPS) - v

    lo, hi = (0.0, v) if c >= 0 else (v, v + 2 * dt * mu * G)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if g(mid) < 0 else (lo, mid)
    return 0.5 * (lo + hi)


def sliding(scenario, c: float = 1.0, v0: float = 0.3, x0: float = 0.62, n=8, dt=0.02):
    """The robot standing, the box sliding along +x on the tabletop from ``x0`` at ``v0``
    [m/s] for two ``slide`` stages, friction −c μ f_n v̂ on it (c = 1: Coulomb; the box
    stops within the first stage), then c_K = sticking on the top. The box's wrench is
    about its bottom face centre, its moment keeping the box from tipping."""
    mu, m = scenario.interface("tabletop").friction, scenario.box.mass
    half_z = scenario.box.size[2] / 2
    z = scenario.table.top + half_z
    speeds, xs = [v0], [x0]
    for _ in range(n):
        speeds.append(_next_speed(speeds[-1], dt, c, mu))
        xs.append(xs[-1] + dt * speeds[-1])
    poses = [np.array([x, 0.0, z, 0.0, 0.0, 0.0, 1.0]) for x in xs]
    twists = np.zeros((n + 1, 6))
    twists[:, 0] = speeds
    modes = ["tabletop:slide"] * 2 + ["tabletop:stick"]
    traj = _trajectory(scenario, poses, twists, modes, dt, box_wrench=False)
    W = np.array(traj.wrenches)
    k = traj.interfaces.index("box_bottom")
    for i in range(n):
        fx = m * (speeds[i + 1] - speeds[i]) / dt  # what moves the box from ν_i to ν_{i+1}
        W[i, k, :3] = [fx, 0.0, m * G]
        W[i, k, 3:] = [0.0, half_z * fx, 0.0]  # −(p − x) × f: no tipping moment
    return traj.replace(wrenches=W, hold_wrenches=W[-1].copy())


def test_coulomb_sliding_box_is_valid(scenario):
    """A box that slides to a stop under −μ f_n v̂ passes every check, sliding_friction tiny."""
    traj = sliding(scenario)
    report = validate(traj)
    assert report.valid, report.failures
    assert report.residuals["sliding_friction"] < 1e-6
    assert report.residuals["object_newton_euler"] < 1e-9
    assert traj.object_twist[1, 0] > 0.1  # it does slip, at the full Coulomb force
    assert traj.object_twist[-1, 0] < 1e-6  # and comes to rest


@pytest.mark.parametrize(
    ("c", "why"),
    [(-1.0, "friction along the slip"), (0.5, "half the sliding magnitude: static friction")],
)
def test_sliding_friction_cheats_fail_it_alone(scenario, c, why):
    """The same motion made with another friction law fails sliding_friction and nothing else."""
    report = validate(sliding(scenario, c=c))
    assert report.failed_checks == ("sliding_friction",), (why, report.failures)
    assert "box_bottom on tabletop" in report.failures[0]


def test_static_friction_on_a_slide_contact_at_rest_fails(scenario):
    """A box held at rest by a tangential force on a ``slide`` contact fails: it does not
    slip, so Coulomb's rule gives it no friction (a sticking stage must hold it)."""
    traj = sliding(scenario, v0=0.0)
    W = np.array(traj.wrenches)
    W[:, traj.interfaces.index("box_bottom"), 0] = 1.0  # 1 N of friction on a box at rest
    report = validate(traj.replace(wrenches=W))
    assert "sliding_friction" in report.failed_checks
    assert "sliding_friction" not in validate(traj).failed_checks


def test_shared_rule_numbers():
    """common.sliding: full Coulomb force opposite a fast slip, none at rest, ε at 1 cm/s."""
    Rp = np.eye(3)
    v = slip_velocity(np.zeros(3), np.array([0.01, 0.0, 0.0]), 0.1)  # 0.1 m/s along x
    assert np.allclose(v, [0.1, 0.0])
    fn, mu = 10.0, 0.5
    opposed = np.array([-mu * fn * 0.1 / np.hypot(0.1, SLIP_EPS), 0.0, fn])
    assert np.allclose(sliding_residual(opposed, Rp, mu, v), 0.0)
    assert sliding_residual(np.array([0.0, 0.0, fn]), Rp, mu, np.zeros(2)) == pytest.approx(0.0)
    slow = np.array([SLIP_EPS, 0.0])
    half = np.array([-mu * fn / np.sqrt(2.0), 0.0, fn])
    assert np.allclose(sliding_residual(half, Rp, mu, slow), 0.0)


def test_a_recorded_drag_is_valid_and_its_friction_opposes_the_slip():
    """floor_drag's two-hand drag from the search validates, its family is a drag, the
    floor's friction on the box points against its slip (+x while it slides in), and the
    same plan with that friction turned along the slip is refused by sliding_friction."""
    from pathlib import Path

    from locoman.common.families import family
    from locoman.common.trajectory import Trajectory

    plan = Trajectory.load(
        Path(__file__).resolve().parents[1] / "data" / "floor_drag_validated.npz"
    )
    assert validate(plan).valid
    assert family(list(plan.modes), load_scenario("floor_drag"), plan) == "two-hand drag"
    k, slide = plan.interfaces.index("box_bottom"), plan.mode_index == 1
    dx = np.diff(plan.object_pose[:, 0])[slide]
    fx = plan.wrenches[slide, k, 0]
    moving = dx < -1e-3  # [m] per interval: the box slides in, toward the robot
    assert moving.sum() >= 4 and np.all(fx[moving] > 0)
    w = np.array(plan.wrenches)
    w[slide, k, :2] *= -1.0
    assert "sliding_friction" in validate(plan.replace(wrenches=w)).failed_checks
