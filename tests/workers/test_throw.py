"""Throw warm start (workers.trajopt.throw): ballistic plan, release pose and velocity."""

from __future__ import annotations

import numpy as np
import pytest

from locoman.common.geometry import table_box
from locoman.common.modes import Prefix
from locoman.common.robot.body import GRAVITY
from locoman.common.scenario_files import load_scenario
from locoman.workers.kinematic import initial_configuration
from locoman.workers.trajopt.throw import plan_flight, shape_throws
from tests.workers.test_trajopt import THROW


@pytest.fixture(scope="module")
def sc():
    return load_scenario("scenario2")


def test_flight_plan_lands_in_goal_clears_edge_and_stops(sc):
    """The planned arc ends in X_goal on the tabletop, descending, clear of the edge, stoppable."""
    half = np.array(sc.box.size) / 2
    z_land = sc.table.top + half[2]
    f = plan_flight(sc, [0.27, 0.0, 1.0], half, z_land, mu=0.5)
    assert f is not None
    end = f.p_release + f.v0 * f.duration + 0.5 * GRAVITY * f.duration**2
    np.testing.assert_allclose(end, f.p_land, atol=1e-9)
    assert sc.goal.region_x[0] <= f.p_land[0] <= sc.goal.region_x[1]
    assert (f.v0 + GRAVITY * f.duration)[2] <= 0.0
    c, h = table_box(sc)
    for t in np.linspace(0, f.duration, 200)[1:-1]:
        p = f.p_release + f.v0 * t + 0.5 * GRAVITY * t * t
        if p[0] + half[0] > c[0] - h[0]:
            assert p[2] - half[2] > sc.table.top
    lo, hi = sc.trajopt.stage_duration
    assert lo <= f.duration <= hi


def test_no_flight_plan_when_the_duration_cannot_reach(sc):
    """A flight time far too short to rise 0.7 m and clear the edge yields no plan."""
    half = np.array(sc.box.size) / 2
    assert plan_flight(sc, [0.27, 0.0, 1.0], half, 1.725, 0.5, durations=[0.1]) is None


@pytest.mark.slow
def test_throw_warm_start_releases_upright_on_a_ballistic_arc(sc):
    """The throw's shaped configurations hold the box upright at release, flying to X_goal."""
    from locoman.common.robot import load_robot
    from locoman.workers.kinematic import solve_prefix

    prefix = Prefix.parse(";".join(THROW), sc)
    configs = solve_prefix(sc, prefix).configurations
    configs = [initial_configuration(sc), *configs[1:]]
    model = load_robot().model
    shaped, T, vel, paths = shape_throws(sc, prefix, configs, model, np.full(3, 1.5), [2])
    assert set(vel) == {2}
    rel, land = shaped[2][1], shaped[3][1]
    np.testing.assert_allclose(rel[3:], land[3:], atol=1e-9)  # flies without turning
    v_box = vel[2][1]
    end = rel[:3] + v_box * T[2] + 0.5 * GRAVITY * T[2] ** 2
    np.testing.assert_allclose(end, land[:3], atol=1e-9)
    qs, poses = paths[1]  # the carry: box and palms keep their grasp at every knot
    import pinocchio as pin

    data = model.createData()
    fid = model.getFrameId("left_palm")
    rel0 = None
    for q, pose in zip(qs, poses, strict=True):
        pin.framesForwardKinematics(model, data, q)
        rel = data.oMf[fid].inverse() * pin.XYZQUATToSE3(pose)
        rel0 = rel0 or rel
        assert np.abs(pin.log6(rel0.inverse() * rel).vector).max() < 1e-3
