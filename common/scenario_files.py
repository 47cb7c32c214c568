"""Scenario files: find, read and check a TOML file into the ``common.scenario`` types.

The shipped scenarios are package data (``common/scenarios/*.toml``, found with
``importlib.resources``, so an installed ``locoman`` has them outside a checkout);
``$LOCOMAN_SCENARIOS`` names another folder. ``scenario_digest`` is the SHA-256 of a
file's text: jobs name their scenario by it. Every key read here is documented in the
README's "Scenario files" section.
"""

from __future__ import annotations

import hashlib
import math
import os
import tomllib
from importlib import resources
from pathlib import Path

from locoman.common.errors import ModeError, ScenarioError
from locoman.common.fields import Fields
from locoman.common.modes import initial_mode
from locoman.common.scenario import (
    BODIES,
    CONTACT_TYPES,
    DEFAULT_RULES,
    EXPANSIONS,
    FACES,
    KINEMATIC_NLP_SOLVERS,
    ORDERS,
    RULES,
    TRAJOPT_NLP_SOLVERS,
    BoxSpec,
    Goal,
    Interface,
    KinematicSettings,
    RobotSpec,
    Scenario,
    SearchSettings,
    TableSpec,
    TrajoptSettings,
)

TOP_KEYS = (
    "name",
    "description",
    "robot",
    "object",
    "environment",
    "interfaces",
    "contacts",
    "initial",
    "goal",
    "search",
    "solver",
)


def shipped_dir() -> Path:
    """The folder of the scenario files installed with the package."""
    return Path(str(resources.files("locoman.common") / "scenarios"))


def scenario_digest(text: str) -> str:
    """SHA-256 (hex) of a scenario's text: how jobs and worker caches name a scenario."""
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def scenario_names() -> list[str]:
    """Names of the scenario files shipped with the package (or ``$LOCOMAN_SCENARIOS``)."""
    folder = Path(os.environ.get("LOCOMAN_SCENARIOS") or shipped_dir())
    if not folder.is_dir():
        raise ScenarioError(f"LOCOMAN_SCENARIOS={folder}: no such directory")
    return sorted(p.stem for p in folder.glob("*.toml"))


def scenario_descriptions() -> dict[str, str]:
    """Name → one-line ``description`` of every scenario ``scenario_names`` lists (a file
    that does not parse says so in its line instead)."""
    folder = Path(os.environ.get("LOCOMAN_SCENARIOS") or shipped_dir())
    out = {}
    for name in scenario_names():
        try:
            table = tomllib.loads((folder / f"{name}.toml").read_text(encoding="utf-8"))
            out[name] = str(table.get("description", "-"))
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
            out[name] = f"(unreadable: {exc})"
    return out


def resolve(name_or_path: str | os.PathLike) -> Path:
    """A scenario name (``scenario1``) or a path to a ``.toml`` file -> the file's path."""
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        if not path.is_file():
            raise ScenarioError(f"{path}: no such scenario file")
        return path
    folder = Path(os.environ.get("LOCOMAN_SCENARIOS") or shipped_dir())
    candidate = folder / f"{name_or_path}.toml"
    if not candidate.is_file():
        raise ScenarioError(
            f"unknown scenario {str(name_or_path)!r}; valid: {', '.join(scenario_names())}"
            " (or a path to a .toml file)"
        )
    return candidate


def load_scenario(name_or_path: str | os.PathLike) -> Scenario:
    """Load and validate a scenario by name or path; raises ``ScenarioError`` in one line."""
    path = resolve(name_or_path)
    return parse_scenario(path.read_text(encoding="utf-8"), source=str(path))


def parse_scenario(text: str, source: str = "<scenario>") -> Scenario:
    """Parse TOML text into a ``Scenario``; every check names ``source`` and the field."""
    try:
        table = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: not valid TOML: {exc}") from None
    scenario = read_scenario(Fields(table, source), text)
    try:
        initial_mode(scenario)  # validates c_init against the interfaces
    except ModeError as exc:
        raise ScenarioError(f"{source}: initial.mode: {exc}") from None
    return scenario


def read_scenario(f: Fields, text: str) -> Scenario:
    f.check_keys(TOP_KEYS)
    box = _box(f.sub("object"))
    floor_friction, table = _environment(f.sub("environment"))
    interfaces = _interfaces(f.sub("interfaces"))
    allowed = _contacts(f.sub("contacts"), interfaces)
    initial = f.sub("initial")
    initial.check_keys(("mode",))
    goal = _goal(f.sub("goal"), interfaces, allowed)
    solver = f.sub("solver")
    solver.check_keys(("kinematic", "trajopt"))
    return Scenario(
        name=f.string("name"),
        description=f.string("description", default="-"),
        source=f.source,
        text=text,
        robot=_robot(f.sub("robot")),
        box=box,
        floor_friction=floor_friction,
        table=table,
        interfaces=interfaces,
        allowed=allowed,
        initial_mode_text=initial.string("mode"),
        goal=goal,
        search=_search(f.sub("search")),
        kinematic=_kinematic(solver.sub("kinematic")),
        trajopt=_trajopt(solver.sub("trajopt")),
    )


def _robot(f: Fields) -> RobotSpec:
    f.check_keys(("urdf", "locked_joints", "base_xy", "base_yaw"))
    return RobotSpec(
        urdf=f.string("urdf", choices=("g1_29dof_rev_1_0",)),
        locked_joints=f.strings("locked_joints", default=[]),
        base_xy=f.vector("base_xy", 2, default=[0.0, 0.0]),
        base_yaw=f.number("base_yaw", default=0.0, low=-math.pi, high=math.pi),
    )


def _box(f: Fields) -> BoxSpec:
    f.check_keys(("size", "mass", "inertia", "initial_position", "initial_yaw"))
    size = f.vector("size", 3, low=0.0, strict_low=True)
    mass = f.number("mass", low=0.0, strict_low=True)
    sx, sy, sz = size
    solid = (mass * (sy**2 + sz**2) / 12, mass * (sx**2 + sz**2) / 12, mass * (sx**2 + sy**2) / 12)
    inertia = f.vector("inertia", 3, default=list(solid), low=0.0, strict_low=True)
    a, b, c = inertia
    if a + b < c or a + c < b or b + c < a:
        raise f.fail("inertia", f"violates the triangle inequality, got {list(inertia)}")
    position = f.vector("initial_position", 3)
    if position[2] < sz / 2 - 1e-9:
        raise f.fail("initial_position", f"box penetrates the floor: z must be >= {sz / 2}")
    return BoxSpec(size, mass, inertia, position, f.number("initial_yaw", default=0.0))


def _environment(f: Fields) -> tuple[float, TableSpec]:
    f.check_keys(("floor", "table"))
    floor = f.sub("floor")
    floor.check_keys(("height",))
    if floor.number("height", default=0.0) != 0.0:
        raise floor.fail("height", "only a floor at z = 0 is supported")
    t = f.sub("table")
    t.check_keys(("center_xy", "size"))
    table = TableSpec(t.vector("center_xy", 2), t.vector("size", 3, low=0.0, strict_low=True))
    return 0.0, table


def _interfaces(f: Fields) -> tuple[Interface, ...]:
    result = []
    for name in f.table:
        g = f.sub(name)
        g.check_keys(("active", "body", "frame", "face", "patch", "friction"))
        active = g.boolean("active")
        body = g.string("body", choices=BODIES)
        frame = g.string("frame") if body == "robot" else None
        if body != "robot" and g.has("frame"):
            raise g.fail("frame", f"only robot interfaces have a frame (body is {body!r})")
        face = g.string("face", choices=FACES) if body in ("object", "table") else None
        if body in ("robot", "floor") and g.has("face"):
            raise g.fail("face", f"only object and table interfaces have a face (body is {body!r})")
        patch = g.vector("patch", 2, low=0.0, strict_low=True) if g.has("patch") else None
        if body == "robot" and patch is None:
            raise g.fail("patch", "robot interfaces need patch half extents [m]")
        if active and body in ("floor", "table"):
            raise g.fail("active", f"a {body} interface cannot be active (it never moves)")
        if active and g.has("friction"):
            raise g.fail("friction", "set friction on the passive partner (a contact uses its μ)")
        friction = g.number("friction", default=0.5, low=0.0, strict_low=True)
        result.append(Interface(name, active, body, frame, face, patch, friction))
    if not any(i.active for i in result):
        raise f.fail("", "no active interface")
    return tuple(result)


def _contacts(
    f: Fields, interfaces: tuple[Interface, ...]
) -> dict[str, tuple[tuple[str, str], ...]]:
    names = {i.name: i for i in interfaces}
    active = [i.name for i in interfaces if i.active]
    allowed: dict[str, tuple[tuple[str, str], ...]] = {}
    for name in f.table:
        if name not in names:
            raise f.fail(name, f"unknown interface; valid: {', '.join(names)}")
        if not names[name].active:
            raise f.fail(
                name,
                f"{name!r} is passive; only active interfaces list contacts: " + ", ".join(active),
            )
        g = f.sub(name)
        g.check_keys(("partners", "types"))
        partners = g.strings("partners")
        types = g.strings("types", default=["stick"])
        for p in partners:
            if p not in names:
                raise g.fail("partners", f"unknown interface {p!r}; valid: {', '.join(names)}")
            if p == name or names[p].active:
                raise g.fail("partners", f"{p!r} must be a passive interface other than {name!r}")
            if names[p].body == names[name].body:
                raise g.fail("partners", f"{name!r} and {p!r} are on the same body")
        for t in types:
            if t not in CONTACT_TYPES:
                raise g.fail(
                    "types", f"unknown contact type {t!r}; valid: " + ", ".join(CONTACT_TYPES)
                )
        allowed[name] = tuple((p, t) for p in partners for t in types)
    for name in active:
        allowed.setdefault(name, ())
    return {name: allowed[name] for name in active}


def _goal(f: Fields, interfaces: tuple[Interface, ...], allowed) -> Goal:
    f.check_keys(("interface", "partner", "region_x", "region_y", "support", "robot_at_rest"))
    active = [i.name for i in interfaces if i.active]
    interface = f.string("interface", choices=active)
    partners = sorted({p for p, _ in allowed[interface]})
    partner = f.string("partner", choices=partners)
    robot = [i.name for i in interfaces if i.active and i.body == "robot"]
    support = f.strings("support", default=[n for n in ("left_foot", "right_foot") if n in robot])
    for name in support:
        if name not in robot:
            raise f.fail("support", f"unknown robot interface {name!r}; valid: " + ", ".join(robot))
    if not support:
        raise f.fail("support", "needs at least one interface; valid: " + ", ".join(robot))
    at_rest = f.boolean("robot_at_rest", default=True)
    return Goal(
        interface, partner, f.interval("region_x"), f.interval("region_y"), tuple(support), at_rest
    )


def _search(f: Fields) -> SearchSettings:
    f.check_keys(
        (
            "depth",
            "beta",
            "iterations",
            "max_changes",
            "seed",
            "expansion",
            "widening_k",
            "widening_alpha",
            "order",
            "goal_only_at_limit",
            "rules",
            "max_in_flight",
        )
    )
    preset_name = f.string("rules", default=DEFAULT_RULES, choices=tuple(RULES))
    preset = RULES[preset_name]
    values = dict(
        depth=f.integer("depth", low=1),
        beta=f.number("beta", low=0.0),
        iterations=f.integer("iterations", low=1),
        max_changes=f.integer("max_changes", low=1),
        seed=f.integer("seed", default=0, low=0),
        expansion=f.string("expansion", default=preset["expansion"], choices=EXPANSIONS),
        widening_k=f.number("widening_k", default=1.0),
        widening_alpha=f.number("widening_alpha", default=0.5),
        order=f.string("order", default=preset["order"], choices=ORDERS),
        goal_only_at_limit=f.boolean("goal_only_at_limit", default=preset["goal_only_at_limit"]),
    )
    same = all(values[key] == value for key, value in preset.items())
    values["rules"] = preset_name if same else "custom"
    values["max_in_flight"] = f.integer("max_in_flight", default=0, low=0)
    try:  # the expansion rule's ranges are checked by SearchSettings itself
        return SearchSettings(**values)
    except ScenarioError as exc:
        raise ScenarioError(f"{f.source}: {exc}") from None


def _kinematic(f: Fields) -> KinematicSettings:
    f.check_keys(
        (
            "contact_margin",
            "collision_margin",
            "w_posture",
            "w_base",
            "w_goal",
            "tolerance",
            "max_iterations",
            "nlp_solver",
            "relaxed_check",
            "statics_check",
        )
    )
    return KinematicSettings(
        contact_margin=f.number("contact_margin", low=0.0),
        collision_margin=f.number("collision_margin", low=0.0),
        w_posture=f.number("w_posture", low=0.0),
        w_base=f.number("w_base", low=0.0),
        w_goal=f.number("w_goal", default=1000.0, low=0.0),
        tolerance=f.number("tolerance", low=0.0, strict_low=True),
        max_iterations=f.integer("max_iterations", low=1),
        nlp_solver=f.string("nlp_solver", default="incremental", choices=KINEMATIC_NLP_SOLVERS),
        relaxed_check=f.boolean("relaxed_check", default=True),
        statics_check=f.boolean("statics_check", default=True),
    )


def _trajopt(f: Fields) -> TrajoptSettings:
    f.check_keys(
        (
            "knots_per_stage",
            "stage_duration",
            "w_time",
            "w_jerk",
            "w_regularisation",
            "tolerance",
            "max_iterations",
            "nlp_solver",
        )
    )
    return TrajoptSettings(
        knots_per_stage=f.integer("knots_per_stage", low=2),
        stage_duration=f.interval("stage_duration", low=1e-3),
        w_time=f.number("w_time", low=0.0),
        w_jerk=f.number("w_jerk", low=0.0),
        w_regularisation=f.number("w_regularisation", low=0.0),
        tolerance=f.number("tolerance", low=0.0, strict_low=True),
        max_iterations=f.integer("max_iterations", low=1),
        nlp_solver=f.string("nlp_solver", default="adaptive", choices=TRAJOPT_NLP_SOLVERS),
    )
