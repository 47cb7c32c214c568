"""Scenario files: both shipped files load; malformed files fail with one clear line."""

from __future__ import annotations

import pytest

from locoman.common.errors import ScenarioError
from locoman.common.modes import all_modes, is_goal_mode
from locoman.common.scenario import KINEMATIC_NLP_SOLVERS, TRAJOPT_NLP_SOLVERS
from locoman.common.scenario_files import load_scenario, parse_scenario, resolve, scenario_names

BASE = resolve("scenario1").read_text()


def test_shipped_scenarios_are_listed():
    """Both paper scenarios are shipped and discoverable by name."""
    assert {"scenario1", "scenario2"} <= set(scenario_names())


@pytest.mark.parametrize("name,top", [("scenario1", 0.8), ("scenario2", 1.6)])
def test_scenarios_load_with_48_modes(name, top):
    """Each scenario has 5 active interfaces, 48 modes, 12 goal modes (box on the tabletop
    with a foot on the floor) and its table height."""
    s = load_scenario(name)
    assert s.active == ("left_hand", "right_hand", "left_foot", "right_foot", "box_bottom")
    assert s.passive == ("box_left", "box_right", "floor", "tabletop")
    assert len(all_modes(s)) == 48
    goals = [m for m in all_modes(s) if is_goal_mode(m, s)]
    assert len(goals) == 12
    assert all(not (m["left_foot"].free and m["right_foot"].free) for m in goals)
    assert s.table.top == pytest.approx(top)
    assert s.search.depth == 3 and s.search.max_changes == 3


def test_scenarios_differ_only_in_table_and_budget():
    """Scenario 2 is scenario 1 with a 1.6 m table and 2000 iterations."""
    a, b = load_scenario("scenario1"), load_scenario("scenario2")
    assert a.box == b.box and a.interfaces == b.interfaces and a.allowed == b.allowed
    assert (a.search.iterations, b.search.iterations) == (250, 2000)


def test_the_goal_height_is_the_goal_surfaces():
    """The goal surface's height: the tabletop's where the goal is on the table, 0 for
    a floor goal; the box rests there with its goal face down (centre half a box up)."""
    from locoman.common.reach import goal_centre_z

    s1, drag = load_scenario("scenario1"), load_scenario("floor_drag")
    assert s1.goal_height == pytest.approx(0.8) and drag.goal_height == 0.0
    assert s1.goal_on_table and not drag.goal_on_table
    assert goal_centre_z(s1) == pytest.approx(0.8 + 0.125)
    assert goal_centre_z(drag) == pytest.approx(0.125)


def test_scenario_is_immutable():
    """A Scenario cannot be modified after validation."""
    s = load_scenario("scenario1")
    with pytest.raises(AttributeError):
        s.name = "other"  # type: ignore[misc]


def test_box_rests_on_floor_initially():
    """The initial box pose rests on the floor and sits in front of the robot, off the table."""
    s = load_scenario("scenario1")
    x, y, z = s.box.initial_position
    assert z == pytest.approx(s.box.size[2] / 2)
    table_front = s.table.center_xy[0] - s.table.size[0] / 2
    assert 0.15 < x - s.box.size[0] / 2 and x + s.box.size[0] / 2 < table_front


MALFORMED = [
    ("not toml", lambda t: t + "\n[[[", "not valid TOML"),
    ("missing object", lambda t: t.replace("[object]", "[objekt]"), "unknown key"),
    ("negative mass", lambda t: t.replace("mass = 1.0", "mass = -1.0"), "object.mass: must be > 0"),
    (
        "bad size",
        lambda t: t.replace("size = [0.20, 0.30, 0.25]", "size = [0.20, 0.30]"),
        "object.size: must be a list of 3 numbers",
    ),
    (
        "box in floor",
        lambda t: t.replace("[0.27, 0.0, 0.125]", "[0.27, 0.0, 0.05]"),
        "object.initial_position: box penetrates the floor",
    ),
    (
        "unknown body",
        lambda t: t.replace('body = "table"', 'body = "chair"'),
        "interfaces.tabletop.body: unknown value 'chair'",
    ),
    (
        "unknown partner",
        lambda t: t.replace('partners = ["box_left"]', 'partners = ["box_top"]'),
        "contacts.left_hand.partners: unknown interface 'box_top'",
    ),
    (
        "unknown contact type",
        lambda t: t.replace('types = ["stick"]', 'types = ["glue"]', 1),
        "contacts.left_hand.types: unknown contact type 'glue'; valid: stick, slide",
    ),
    (
        "contacts of passive",
        lambda t: t.replace("[contacts.box_bottom]", "[contacts.floor]"),
        "contacts.floor: 'floor' is passive",
    ),
    (
        "unknown contacts interface",
        lambda t: t.replace("[contacts.left_foot]", "[contacts.left_knee]"),
        "contacts.left_knee: unknown interface",
    ),
    (
        "initial unknown interface",
        lambda t: t.replace('mode = "left_hand=free', 'mode = "left_arm=free'),
        "unknown active interface 'left_arm'",
    ),
    (
        "initial disallowed partner",
        lambda t: t.replace('mode = "left_hand=free', 'mode = "left_hand=floor:stick'),
        "left_hand=floor:stick: not an allowed contact; valid: free, box_left:stick",
    ),
    (
        "initial eq2 violation",
        lambda t: t.replace('mode = "left_hand=free', 'mode = "left_hand=box_left:'),
        "expected 'partner:type' or 'free' (eq. 2)",
    ),
    (
        "goal partner",
        lambda t: t.replace('partner = "tabletop"', 'partner = "box_left"'),
        "goal.partner: unknown value 'box_left'; valid: floor, tabletop",
    ),
    (
        "robot without patch",
        lambda t: t.replace("patch = [0.10, 0.035]\n", "", 1),
        "interfaces.left_foot.patch: robot interfaces need patch",
    ),
    ("zero depth", lambda t: t.replace("depth = 3 ", "depth = 0 "), "search.depth: must be >= 1"),
    (
        "inverted interval",
        lambda t: t.replace("stage_duration = [0.1, 1.5]", "stage_duration = [1.5, 0.1]"),
        "solver.trajopt.stage_duration: must be [low, high]",
    ),
    (
        "missing search key",
        lambda t: t.replace("beta = 1.4142135623730951", ""),
        "search.beta: missing",
    ),
]


@pytest.mark.parametrize("label,edit,message", MALFORMED, ids=[m[0] for m in MALFORMED])
def test_malformed_scenario_is_one_clear_line(label, edit, message, tmp_path):
    """A malformed scenario raises ScenarioError in one line naming the file and the field."""
    text = edit(BASE)
    assert text != BASE, "the edit must change the file"
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    msg = str(err.value)
    assert "\n" not in msg
    assert msg.startswith(str(path)) or "bad.toml" in msg or "mode" in msg
    assert message in msg


def test_unknown_scenario_name_lists_valid():
    """An unknown name lists the valid scenario names."""
    with pytest.raises(ScenarioError, match=r"valid: .*scenario1, scenario2"):
        load_scenario("scenario9")


def test_parse_keeps_text():
    """The parsed scenario keeps its TOML text so workers can rebuild it from a job."""
    s = parse_scenario(BASE, source="inline")
    assert s.text == BASE and s.source == "inline"
    assert parse_scenario(s.text, source="again") == parse_scenario(BASE, source="again")


@pytest.mark.parametrize(
    "section,default,choices",
    [
        ("kinematic", "incremental", KINEMATIC_NLP_SOLVERS),
        ("trajopt", "adaptive", TRAJOPT_NLP_SOLVERS),
    ],
)
def test_nlp_solver_options_are_validated(section, default, choices):
    """``[solver.<section>] nlp_solver``: the shipped default, every choice parses, and an
    unknown name is refused in one line naming the choices."""
    text = resolve("scenario1").read_text()
    line = f'nlp_solver = "{default}"'
    assert text.count(line) == 1
    assert getattr(load_scenario("scenario1"), section).nlp_solver == default
    with pytest.raises(ScenarioError) as err:
        parse_scenario(text.replace(line, 'nlp_solver = "sqp"'))
    assert "valid: " + ", ".join(choices) in str(err.value) and "\n" not in str(err.value)
    for name in choices:
        parsed = parse_scenario(text.replace(line, f'nlp_solver = "{name}"'))
        assert getattr(parsed, section).nlp_solver == name


@pytest.mark.parametrize("key", ["relaxed_check", "statics_check"])
def test_kinematic_checks_are_booleans_on_by_default(key):
    """``[solver.kinematic] relaxed_check`` and ``statics_check``: shipped on, off parses,
    a non-boolean is refused in one line, and a file without the key gets the default (on)."""
    line = f"{key} = true"
    assert BASE.count(line) == 1 and getattr(load_scenario("scenario1").kinematic, key)
    assert not getattr(parse_scenario(BASE.replace(line, f"{key} = false")).kinematic, key)
    with pytest.raises(ScenarioError) as err:
        parse_scenario(BASE.replace(line, f'{key} = "yes"'))
    assert key in str(err.value) and "\n" not in str(err.value)
    assert getattr(parse_scenario(BASE.replace(line, "")).kinematic, key)
