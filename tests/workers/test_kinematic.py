"""Problem (8): verdicts on the issue's reference sequences, checked with pinocchio + coal."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

from locoman.common.geometry import quat_to_matrix, table_box
from locoman.common.modes import Prefix
from locoman.common.robot import coal_distances, collision_pairs, load_robot
from locoman.common.scenario_files import load_scenario
from locoman.workers.kinematic import build, solve, solve_prefix

FEET = "left_foot=floor:stick,right_foot=floor:stick"


def mode(lh: str, rh: str, bb: str) -> str:
    return f"left_hand={lh},right_hand={rh},{FEET},box_bottom={bb}"


INIT = mode("free", "free", "floor:stick")
LIFT = [
    INIT,
    mode("box_left:stick", "box_right:stick", "floor:stick"),
    mode("box_left:stick", "box_right:stick", "free"),
    mode("box_left:stick", "box_right:stick", "tabletop:stick"),
]
ONE_HAND = [
    INIT,
    mode("box_left:stick", "free", "floor:stick"),
    mode("box_left:stick", "free", "free"),
    mode("box_left:stick", "free", "tabletop:stick"),
]
THROW = [
    INIT,
    mode("box_left:stick", "box_right:stick", "free"),
    mode("free", "free", "free"),
    mode("free", "free", "tabletop:stick"),
]
SWITCH = [INIT, mode("free", "free", "tabletop:stick")]
FLOAT = [INIT, mode("free", "free", "free"), mode("free", "free", "tabletop:stick")]
#: a palm on the box while it sticks to the floor, then nothing touches it: at rest, it falls
PUSH_THEN_FLY = [
    INIT,
    mode("box_left:stick", "free", "floor:stick"),
    mode("free", "free", "free"),
    mode("free", "free", "tabletop:stick"),
]
S1, S2 = load_scenario("scenario1"), load_scenario("scenario2")
NO_STATICS = replace(S2, kinematic=replace(S2.kinematic, statics_check=False))


def prefix(scenario, modes):
    return Prefix.parse(";".join(modes), scenario)


@pytest.fixture(scope="module")
def lift_result():
    return solve_prefix(S1, prefix(S1, LIFT))


def frame(robot, q, name):
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    return data.oMf[robot.model.getFrameId(name)]


def box_se3(pose):
    return pin.SE3(quat_to_matrix(pose[3:]), np.asarray(pose[:3]))


def test_lift_and_place_is_feasible(lift_result):
    """Scenario 1 two-handed lift-and-place is feasible and the box ends on the tabletop."""
    r = lift_result
    assert r.feasible, r.reason
    assert len(r.configurations) == 4 and r.status == "Solve_Succeeded"
    assert 0.0 <= r.j_kin < 0.2


def test_lift_configurations_pass_pinocchio_recheck(lift_result):
    """Soles fixed, hand poses fixed on the box, box flat on the top, limits, no penetration."""
    robot = load_robot()
    cfg = lift_result.configurations
    q0 = cfg[0][0]
    for q, _obj in cfg[1:]:
        for sole in ("left_sole", "right_sole"):
            d = frame(robot, q0, sole).inverse() * frame(robot, q, sole)
            assert (
                np.linalg.norm(d.translation) < 1e-4 and np.linalg.norm(pin.log3(d.rotation)) < 1e-3
            )
        assert np.all(q[7:] <= robot.model.upperPositionLimit[7:] + 1e-6)
        assert np.all(q[7:] >= robot.model.lowerPositionLimit[7:] - 1e-6)
        assert abs(np.linalg.norm(q[3:7]) - 1) < 1e-9
    for hand in ("left_palm", "right_palm"):
        rel = [box_se3(o).inverse() * frame(robot, q, hand) for q, o in cfg[1:]]
        for r in rel[1:]:
            assert np.linalg.norm((rel[0].inverse() * r).translation) < 1e-4
    q3, obj3 = cfg[3]
    R = quat_to_matrix(obj3[3:])
    assert R[2, 2] > 1 - 1e-6, "box flat on the tabletop"
    assert obj3[2] == pytest.approx(S1.table.top + S1.box.size[2] / 2, abs=1e-4)
    tc, th = table_box(S1)
    live = collision_pairs(kinds=("robot_object", "robot_table", "arm_body", "arm_arm"))
    live = [p for p in live if "hand" not in p.a and "forearm" not in p.a or p.b != "object"]
    d = coal_distances(robot.model, q3, obj3, np.array(S1.box.size) / 2, tc, th, live)
    assert d.min() > -1e-4


def test_lift_is_out_of_reach_in_scenario2():
    """The same lift-and-place onto the 1.6 m table is infeasible: its last configuration
    alone already is (the relaxation refuses it from both seeds), and so is the joint
    problem without that check, whose reason names every attempt in order (the cold
    solve, then the crouching retry) with its status."""
    r = solve_prefix(S2, prefix(S2, LIFT))
    assert not r.feasible and r.solver == "relaxed" and r.attempts == 2, r.reason
    trace = r.reason.split(" [", 1)[1].rstrip("]").split("; ")
    assert [t.split(":")[0] for t in trace] == ["relaxed standing", "relaxed crouch"]
    joint = replace(S2, kinematic=replace(S2.kinematic, relaxed_check=False))
    r = solve_prefix(joint, prefix(joint, LIFT))
    assert not r.feasible and r.reason and r.attempts == 2
    trace = r.reason.split(" [", 1)[1].rstrip("]").split("; ")
    assert [t.split(":")[0] for t in trace] == ["cold", "crouch"]
    assert trace[-1].startswith(f"crouch: {r.status} ") and trace[-1].endswith(" it")


def test_one_handed_variant_is_feasible_but_cannot_hold_the_box():
    """One hand on its side of the box, box lifted, box on the tabletop: problem (8)
    finds it feasible; the statics check (on by default) refuses it without a solve,
    naming the mode and the palm."""
    r = solve_prefix(
        replace(S1, kinematic=replace(S1.kinematic, statics_check=False)), prefix(S1, ONE_HAND)
    )
    assert r.feasible, r.reason
    r = solve_prefix(S1, prefix(S1, ONE_HAND))
    assert not r.feasible and r.solver == "rule" and r.attempts == 0
    assert (
        r.reason == "statics: c_2: left_hand alone cannot carry the box's weight (friction cones)"
    )
    assert len(r.configurations) == len(ONE_HAND)


def test_two_handed_throw_is_kinematically_feasible():
    """Scenario 2 throw (grasp-and-lift in one transition, flight, landing) is feasible."""
    r = solve_prefix(S2, prefix(S2, THROW))
    assert r.feasible, r.reason
    assert r.configurations[-1][1][2] == pytest.approx(S2.table.top + S2.box.size[2] / 2, abs=1e-4)


#: both palms grasp the box on the floor, then it is on the tabletop with no lift between
GRASP_THEN_PLACE = [*LIFT[:2], mode("box_left:stick", "box_right:stick", "tabletop:stick")]


@pytest.mark.parametrize("modes", [SWITCH, GRASP_THEN_PLACE], ids=["switch", "grasp_then_place"])
def test_direct_switch_floor_to_tabletop_is_refused_without_a_solve(modes):
    """box_bottom switching floor → tabletop directly is refused by the rule, no solve, and
    problem (8) itself (both attempts, without the rule) agrees that it is infeasible."""
    r = solve_prefix(S1, prefix(S1, modes))
    assert not r.feasible and r.solver == "rule" and r.attempts == 0 and r.iterations == 0
    assert "box_bottom cannot touch floor and tabletop" in r.reason, r.reason
    assert len(r.configurations) == len(modes)  # a TO can still be warm-started from them
    nlp = solve(build(S1, prefix(S1, modes)))
    assert not nlp.feasible and nlp.attempts == 2


def test_box_a_palm_held_on_the_floor_cannot_fly_onto_the_table():
    """A box sticking to the floor is at rest at the switch, whatever presses on it: let go
    by everything it only falls (the search sent such one-hand "throws" to problem (10),
    which stalled on each after ~200 iterations)."""
    r = solve_prefix(S2, prefix(S2, PUSH_THEN_FLY))
    assert not r.feasible and r.solver == "rule", r.reason
    assert (
        r.reason == "statics: c_2: the box leaves its support at rest with nothing on it (it falls)"
    )
    r = solve_prefix(NO_STATICS, prefix(S2, PUSH_THEN_FLY))  # the re-check's rule agrees
    assert not r.feasible and "unlaunched_flight" in (r.reason or ""), r.reason


def test_box_nobody_launched_cannot_fly_onto_the_table():
    """Releasing the floor with nothing touching the box cannot bring it up to the table."""
    r = solve_prefix(S2, prefix(S2, FLOAT))
    assert not r.feasible and r.reason.startswith("statics: c_1: the box leaves"), r.reason
    r = solve_prefix(NO_STATICS, prefix(S2, FLOAT))
    assert not r.feasible and "unlaunched_flight" in (r.reason or ""), r.reason


@pytest.mark.parametrize(
    "name,scenario,modes", [("lift", S1, LIFT), ("lift_s2", S2, LIFT), ("throw", S2, THROW)]
)
def test_warm_start_gives_same_verdict(name, scenario, modes):
    """A child warm-started from its parent's configurations gets the cold verdict."""
    parent = solve_prefix(scenario, prefix(scenario, modes[:-1]))
    assert parent.feasible
    cold = solve(build(scenario, prefix(scenario, modes)))
    warm = solve(build(scenario, prefix(scenario, modes), warm_start=parent.configurations))
    assert warm.warm and not cold.warm
    assert warm.feasible == cold.feasible


def test_cli_json_and_bad_sequences():
    """`locoman kin --json` prints the result; a broken chain exits 2 with one line."""
    cmd = [sys.executable, "-m", "coordinator", "kin", "scenario1", "--json", "--sequence"]
    out = subprocess.run([*cmd, ";".join(LIFT[:2])], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    info = json.loads(out.stdout)
    assert info["feasible"] is True and len(info["configurations"]) == 2
    assert set(info) >= {
        "feasible",
        "j_kin",
        "solve_time_s",
        "iterations",
        "status",
        "max_violation",
        "reason",
        "configurations",
    }
    assert (
        len(info["configurations"][1]["q"]) == 36
        and len(info["configurations"][1]["object_pose"]) == 7
    )
    for bad in (";".join(LIFT[1:]), INIT + ";" + INIT, "left_hand=nowhere"):
        out = subprocess.run([*cmd, bad], capture_output=True, text=True, timeout=300)
        assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1
