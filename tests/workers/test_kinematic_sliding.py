"""Problem (8) with sliding contacts (``table_push``): stick → slide → stick on the same
partner keeps the box on the top's surface with its normal opposed at every transition,
its tangential position free across the slide stage and fixed across the sticking ones;
a slide released at the end of its stage still touches its surface there."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from locoman.common.contact_rules import consist_on, contact_on, contacts_at
from locoman.common.geometry import quat_to_matrix
from locoman.common.initial_state import initial_configuration
from locoman.common.modes import Mode, Prefix
from locoman.common.robot import load_robot
from locoman.common.scenario_files import load_scenario
from locoman.workers.kinematic import solve_prefix
from locoman.workers.kinematic.recheck import recheck
from tests.workers.test_trajopt_sliding import FREE, PUSH

P = load_scenario("table_push")
SLIDE_ALONE = [PUSH[0], f"{FREE},box_bottom=tabletop:slide", f"{FREE},box_bottom=free"]


@pytest.fixture(scope="module")
def push_result():
    return solve_prefix(P, Prefix.parse(";".join(PUSH), P))


def _palm_in_box(robot, q, pose, frame):
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    box = pin.SE3(quat_to_matrix(pose[3:]), np.asarray(pose[:3]))
    return box.inverse() * data.oMf[robot.model.getFrameId(frame)]


def test_stick_slide_stick_rules():
    """c_0 stick → c_1 slide → c_2 stick on the tabletop: (9a) keeps the pose into q_1 and
    not into q_2; the contact holds at q_1 and at q_2 (not implied by (9a) at either)."""
    m = [Mode.parse(t, P) for t in PUSH]
    b, t = "box_bottom", "tabletop"
    assert consist_on(m[0], b, t) and not consist_on(m[1], b, t) and consist_on(m[2], b, t)
    assert contact_on(m[0], m[1], b, t) and contact_on(m[1], m[2], b, t)
    assert not contact_on(m[2], m[3], b, t)  # kept sticking: implied by (9a)
    free = Mode.parse(SLIDE_ALONE[2], P)
    assert contact_on(Mode.parse(SLIDE_ALONE[1], P), free, b, t)  # a released slide
    assert (b, t) in contacts_at(Mode.parse(SLIDE_ALONE[1], P), free)
    assert (b, t) not in contacts_at(m[0], free)  # a released stick: (9a) covers it


def test_push_is_feasible_and_the_box_slides_on_the_top(push_result):
    """The push is feasible: the box sits where it stuck at q_1, has slid more than 2 cm
    across the top by q_2 (same height, upright), stays there at q_3, and the sticking
    palms keep their pose on the box from q_1 to q_2; the re-check accepts it."""
    r = push_result
    assert r.feasible, r.reason
    (_, o0), (q1, o1), (q2, o2), (_, o3) = r.configurations
    np.testing.assert_allclose(o1, o0, atol=1e-6)
    assert np.linalg.norm(np.asarray(o2[:2]) - o1[:2]) > 0.02
    assert abs(o2[2] - o0[2]) < 1e-6
    assert np.linalg.norm(quat_to_matrix(o2[3:])[:, 2] - [0, 0, 1]) < 1e-3
    np.testing.assert_allclose(o3, o2, atol=1e-6)
    robot = load_robot()
    for frame in ("left_palm", "right_palm"):
        d = _palm_in_box(robot, q1, o1, frame).inverse() * _palm_in_box(robot, q2, o2, frame)
        assert np.linalg.norm(d.translation) < 1e-4 and np.linalg.norm(pin.log3(d.rotation)) < 1e-3
    prefix = Prefix.parse(";".join(PUSH), P)
    assert recheck(P, robot, prefix, r.configurations, P.kinematic.collision_margin).ok


def test_a_released_slide_touches_its_surface_at_the_switch():
    """The box slides on its own in c_1 and is free in c_2: at q_2 it must still lie on
    the top (it slides up to the switch), so 1 cm above it the re-check refuses it."""
    robot = load_robot()
    q, pose = initial_configuration(P)
    prefix = Prefix.parse(";".join(SLIDE_ALONE), P)
    moved = np.array(pose, dtype=float)
    moved[0] += 0.03
    on = recheck(P, robot, prefix, [(q, pose), (q, pose), (q, moved)], 0.0)
    assert not [f for f in on.failures if f.startswith("contact_distance")], on.failures
    up = moved.copy()
    up[2] += 0.01
    off = recheck(P, robot, prefix, [(q, pose), (q, pose), (q, up)], 0.0)
    assert [f for f in off.failures if f.startswith("contact_distance 0.01")], off.failures


def test_a_box_nothing_pushes_does_not_start_to_slide():
    """The box rests, then slides with nothing on it: sliding friction cannot start a
    slip, so problem (8)'s re-check refuses the push into X_goal that its cost asks for
    (``unpushed_slide``), while with the palms on the box the same slide is feasible."""
    alone = [PUSH[0], f"{FREE},box_bottom=tabletop:slide", f"{FREE},box_bottom=tabletop:stick"]
    r = solve_prefix(P, Prefix.parse(";".join(alone), P))
    assert not r.feasible and "unpushed_slide" in (r.reason or ""), r.reason
    robot = load_robot()
    q, pose = initial_configuration(P)
    still = recheck(P, robot, Prefix.parse(";".join(alone), P), [(q, pose)] * 3, 0.0)
    assert "unpushed_slide" in still.residuals
    assert not [f for f in still.failures if f.startswith("unpushed_slide")]


def test_a_floor_goal_is_measured_on_the_floor():
    """floor_drag's goal lies on the floor: J_kin is 1 at the start (7 cm out of X_goal,
    not 0.8 m under a tabletop) and 0 for the box resting in X_goal on the floor."""
    from locoman.workers.kinematic.solve import goal_distance, j_kin

    d = load_scenario("floor_drag")
    o0 = initial_configuration(d)[1]
    assert goal_distance(d, o0) == pytest.approx(0.44 - 0.37, abs=1e-12)
    assert j_kin(d, o0) == pytest.approx(1.0)
    assert j_kin(d, [0.30, 0.0, 0.125, 0, 0, 0, 1]) == 0.0


def test_the_drag_reaches_its_floor_goal():
    """Palms on the sides, the box slides on the floor, then sticks: problem (8) pulls it
    within 1 cm of X_goal (J_kin ≤ 0.1, a goal node), its height and uprightness kept."""
    d = load_scenario("floor_drag")
    init = "left_hand=free,right_hand=free,left_foot=floor:stick,right_foot=floor:stick"
    held = "left_hand=box_left:stick,right_hand=box_right:stick,"
    held += "left_foot=floor:stick,right_foot=floor:stick"
    seq = [
        f"{init},box_bottom=floor:stick",
        f"{held},box_bottom=floor:slide",
        f"{held},box_bottom=floor:stick",
        f"{init},box_bottom=floor:stick",
    ]
    r = solve_prefix(d, Prefix.parse(";".join(seq), d))
    assert r.feasible, r.reason
    assert r.j_kin <= 0.1
    o = np.asarray(r.configurations[-1][1])
    assert o[0] < 0.38 and o[2] == pytest.approx(0.125, abs=1e-6)
    assert abs(o[3]) < 1e-6 and abs(o[4]) < 1e-6  # upright: roll and pitch zero
