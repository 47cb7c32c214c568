"""The door checks: each refuses a tampered copy of a valid scene, naming what is wrong."""

from __future__ import annotations

import numpy as np
import pytest

from locoman.common import door
from locoman.common.errors import ScenarioError
from locoman.common.scenario_files import parse_scenario, resolve, scenario_names

BASE = resolve("scenario1").read_text(encoding="utf-8")


def tampered(*edits: tuple[str, str]) -> door.DoorReport:
    text = BASE
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new)
    return door.inspect(parse_scenario(text, source="tampered.toml"))


def checks(report: door.DoorReport) -> set[str]:
    return {f.check for f in report.errors}


def test_every_shipped_scene_passes_the_door():
    """Every scene shipped with the package passes every door check."""
    for name in scenario_names():
        report = door.inspect(parse_scenario(resolve(name).read_text(), source=name))
        assert report.ok, report.lines()


def test_a_box_against_the_standing_foot_is_refused_naming_the_pair_and_distance():
    """A flat 2.5 kg box 4 cm closer than scenario 1's: refused, the foot sphere, the box
    and the penetration named (every successor would be infeasible)."""
    report = tampered(
        ("size = [0.20, 0.30, 0.25]", "size = [0.20, 0.30, 0.12]"),
        ("mass = 1.0 ", "mass = 2.5 "),
        ("initial_position = [0.27, 0.0, 0.125]", "initial_position = [0.23, 0.0, 0.06]"),
    )
    assert checks(report) == {"clearance"}
    for finding in report.errors:  # each foot
        assert "foot" in finding.message and "vs box" in finding.message
        assert "mm inside" in finding.message and "collision margin 10.0 mm" in finding.message
    with pytest.raises(ScenarioError, match=r"^tampered.toml: clearance: at x_init .*foot"):
        report.require()


def test_a_table_edge_through_the_standing_hand_is_refused():
    """A 1.4 m table 2 cm closer than scenario 1's: the standing hand is inside the table,
    named with its penetration."""
    report = tampered(
        ("center_xy = [0.70, 0.0]", "center_xy = [0.68, 0.0]"),
        ("size = [0.60, 1.00, 0.80]", "size = [0.60, 1.00, 1.40]"),
    )
    messages = [f.message for f in report.errors]
    assert any("hand" in m and "vs table" in m and "mm inside" in m for m in messages)


def test_several_pairs_just_above_the_margin_are_refused_as_problem_8_would():
    """The box's front face 10.5 mm from the table: the exact distance keeps the 10 mm
    margin, but the soft minimum of problem (8)'s box-table row over the face's eight
    sample points does not, so every successor would be infeasible: refused, naming both."""
    report = tampered(("initial_position = [0.27,", "initial_position = [0.2895,"))
    (finding,) = report.errors
    assert "box vs table is 10.5 mm apart (8 pairs of its group" in finding.message
    assert "problem (8)'s collision row is 3.6 mm" in finding.message
    assert tampered(("initial_position = [0.27,", "initial_position = [0.26,")).ok


def test_a_box_touching_the_table_at_x_init_is_refused():
    """The box within the margin of the table's front face: box vs table named."""
    report = tampered(("initial_position = [0.27,", "initial_position = [0.295,"))
    assert any("box vs table" in f.message for f in report.errors)


def test_a_box_that_floats_or_sinks_at_x_init_is_refused():
    """c_init puts the box on the floor: 5 mm above it is refused; so is a c_init in which
    the box touches nothing."""
    above = tampered(
        ("initial_position = [0.27, 0.0, 0.125]", "initial_position = [0.27, 0.0, 0.13]")
    )
    assert checks(above) == {"contacts"}
    assert "box_bottom on floor but at x_init it is 5.0 mm above it" in above.errors[0].message
    free = tampered(('box_bottom=floor:stick"', 'box_bottom=free"'))
    assert any("the box touches nothing" in f.message for f in free.errors)


def test_a_robot_that_touches_nothing_at_x_init_is_refused():
    """A c_init with both feet free: the robot would fall; refused."""
    report = tampered(
        ("left_foot=floor:stick,right_foot=floor:stick", "left_foot=free,right_foot=free")
    )
    assert any("the robot touches nothing" in f.message for f in report.errors)


def test_the_standing_posture_outside_a_joint_limit_is_refused():
    """The joint-limit check names the joint and its range (a posture the file cannot set,
    so the check is fed a tampered configuration)."""
    from locoman.common.robot import load_robot

    robot = load_robot()
    q = np.array(robot.q_standing)
    knee = robot.model.joints[robot.model.getJointId("left_knee_joint")].idx_q
    q[knee] = -0.5
    (finding,) = door._joint_limits(robot, q)
    assert "left_knee_joint = -0.5 rad" in finding.message and "outside [" in finding.message
    assert door._joint_limits(robot, np.array(robot.q_standing)) == []


def test_a_goal_region_beyond_the_tabletop_is_refused():
    """A goal region reaching off the table's front edge is refused naming the axis."""
    report = tampered(("region_x = [0.44, 0.90]", "region_x = [0.30, 0.90]"))
    assert checks(report) == {"goal_region"}
    assert "goal.region_x [0.3, 0.9] m reaches beyond the tabletop" in report.errors[0].message


def test_a_goal_region_the_box_cannot_fit_in_is_refused():
    """A region along the front edge where no box centre keeps the box on the top."""
    report = tampered(("region_x = [0.44, 0.90]", "region_x = [0.41, 0.44]"))
    assert checks(report) == {"goal_region"}
    assert "fits nowhere on the tabletop" in report.errors[0].message


def test_a_box_face_too_small_for_a_palm_is_refused():
    """An 8 cm tall box: its side faces cannot take the palm patch plus the margin."""
    report = tampered(
        ("size = [0.20, 0.30, 0.25]", "size = [0.20, 0.30, 0.08]"),
        ("initial_position = [0.27, 0.0, 0.125]", "initial_position = [0.27, 0.0, 0.04]"),
    )
    assert "palm_patch" in checks(report)
    assert any("cannot take left_hand's patch" in f.message for f in report.errors)


def test_a_table_over_the_standing_footprint_is_refused():
    """A low platform under the left foot: the footprint check refuses it."""
    report = tampered(
        ("center_xy = [0.70, 0.0]", "center_xy = [0.05, 0.45]"),
        ("size = [0.60, 1.00, 0.80]", "size = [0.30, 0.65, 0.01]"),
        ("region_x = [0.44, 0.90]", "region_x = [0.0, 0.05]"),
        ("region_y = [-0.40, 0.40]", "region_y = [0.40, 0.45]"),
    )
    assert "footprint" in checks(report)


def test_a_goal_above_reach_is_a_warning_not_an_error():
    """A 1.6 m table passes the door with a reach warning naming the reach used; a 1.4 m
    table (the robot steps to its edge) is within reach."""
    report = tampered(("size = [0.60, 1.00, 0.80]", "size = [0.60, 1.00, 1.60]"))
    assert report.ok and [f.check for f in report.warnings] == ["reach"]
    assert "the box must be thrown" in report.warnings[0].message
    assert f"reaches {report.reach['left']:.2f} m" in report.warnings[0].message
    assert door.inspect(parse_scenario(BASE, source="s1")).warnings == ()
    assert tampered(("size = [0.60, 1.00, 0.80]", "size = [0.60, 1.00, 1.40]")).warnings == ()


def test_run_and_submit_refuse_a_bad_scene_before_the_database(tmp_path):
    """``submit`` and ``run`` of a scene the door refuses exit 2 in one line and create no
    database file; ``scenario check`` prints the error and exits 2."""
    from typer.testing import CliRunner

    from locoman.coordinator.cli import app

    bad = tmp_path / "bad.toml"
    bad.write_text(BASE.replace("initial_position = [0.27,", "initial_position = [0.20,"))
    db = tmp_path / "x.db"
    runner = CliRunner()
    for argv in (["submit", str(bad), "--db", str(db)], ["run", str(bad), "--db", str(db)]):
        out = runner.invoke(app, argv)
        assert out.exit_code == 2 and "clearance: at x_init" in out.output, out.output
    assert not db.exists()
    out = runner.invoke(app, ["scenario", "check", str(bad)])
    assert out.exit_code == 2 and "error:" in out.output and "vs box" in out.output
    out = runner.invoke(app, ["scenario", "check", "scenario2"])
    assert out.exit_code == 0 and "warning:" in out.output and "passes the door" in out.output
