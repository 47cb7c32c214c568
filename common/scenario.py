"""Scenario files -> an immutable, validated ``Scenario`` (paper Sec. II-B, Table I, Sec. IV).

A scenario names the robot, the object (a box), the environment (floor, table),
the interfaces I with the active subset I^act, the allowed contacts per active
interface with their contact types Θ, the initial mode c_init, the goal (X_goal
and the discrete goal) and the search and solver settings. The file format is
documented key by key in the README. Units: [m], [kg], [rad], [s], [N].
"""

from __future__ import annotations

import os
import tomllib
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

from common.errors import ModeError, ScenarioError
from common.fields import Fields

CONTACT_TYPES = ("stick", "slide")
BODIES = ("robot", "object", "floor", "table")
FACES = ("+x", "-x", "+y", "-y", "+z", "-z")
SCENARIO_DIR = Path(__file__).resolve().parent.parent / "scenarios"


@dataclass(frozen=True)
class RobotSpec:
    """The humanoid: URDF name in example-robot-data, locked joints, base placement [m, rad]."""

    urdf: str
    locked_joints: tuple[str, ...]
    base_xy: tuple[float, float]
    base_yaw: float


@dataclass(frozen=True)
class BoxSpec:
    """The manipulated rigid box: size [m], mass [kg], diagonal inertia [kg m^2], initial pose."""

    size: tuple[float, float, float]
    mass: float
    inertia: tuple[float, float, float]
    initial_position: tuple[float, float, float]
    initial_yaw: float


@dataclass(frozen=True)
class TableSpec:
    """A table modelled as a solid box standing on the floor; its top is at ``size[2]`` [m]."""

    center_xy: tuple[float, float]
    size: tuple[float, float, float]

    @property
    def top(self) -> float:
        return self.size[2]


@dataclass(frozen=True)
class Interface:
    """An interface i ∈ I (eq. 1): a robot frame, a face of the box, the floor or the tabletop.

    ``patch`` holds half extents [m] of the contact patch in the interface frame's x/y;
    ``None`` means the whole face (box, table) or unbounded (floor).
    """

    name: str
    active: bool
    body: str
    frame: str | None = None
    face: str | None = None
    patch: tuple[float, float] | None = None
    friction: float = 0.5


@dataclass(frozen=True)
class Goal:
    """X_goal: the box's bottom on ``partner`` with its centre in the region [m]; discrete goal.

    A goal mode also needs support: one of ``support`` in contact (the robot ends on its
    feet, not in the air); ``robot_at_rest`` asks v_N = 0 of problem (10).
    """

    interface: str
    partner: str
    region_x: tuple[float, float]
    region_y: tuple[float, float]
    #: Active robot interfaces of which at least one must be in contact in c_K ("any of").
    support: tuple[str, ...] = ("left_foot", "right_foot")
    #: Whether the robot must be at rest (v_N = 0) at the last knot.
    robot_at_rest: bool = True


@dataclass(frozen=True)
class SearchSettings:
    """MCTS settings (Sec. III-C): depth limit, β of eq. (17), iterations, Γ's max_changes."""

    depth: int
    beta: float
    iterations: int
    max_changes: int
    seed: int


@dataclass(frozen=True)
class KinematicSettings:
    """Problem (8): margins [m], posture weights, IPOPT tolerance, iteration cap, solver."""

    contact_margin: float
    collision_margin: float
    w_posture: float
    w_base: float
    w_goal: float
    tolerance: float
    max_iterations: int
    nlp_solver: str = "incremental"  # one of KINEMATIC_NLP_SOLVERS


#: ``[solver.kinematic] nlp_solver``: "incremental" solves only q_D from the parent's
#: configurations (IPOPT on the depth-1 NLP) and falls back to "ipopt" (the joint
#: problem (8), IPOPT + MUMPS) when it does not certify the prefix.
KINEMATIC_NLP_SOLVERS = ("incremental", "ipopt")


@dataclass(frozen=True)
class TrajoptSettings:
    """Problem (10): knots per stage, stage duration bounds [s], weights, tolerance."""

    knots_per_stage: int
    stage_duration: tuple[float, float]
    w_time: float
    w_jerk: float
    w_regularisation: float
    tolerance: float
    max_iterations: int


@dataclass(frozen=True)
class Scenario:
    """A validated scenario; ``interfaces`` keeps the file order (active ones order a Mode)."""

    name: str
    description: str
    source: str
    text: str
    robot: RobotSpec
    box: BoxSpec
    floor_friction: float
    table: TableSpec
    interfaces: tuple[Interface, ...]
    allowed: dict[str, tuple[tuple[str, str], ...]] = field(hash=False)
    initial_mode_text: str = ""
    goal: Goal | None = None
    search: SearchSettings | None = None
    kinematic: KinematicSettings | None = None
    trajopt: TrajoptSettings | None = None

    @cached_property
    def active(self) -> tuple[str, ...]:
        """I^act in file order: the order of every Mode's contact states."""
        return tuple(i.name for i in self.interfaces if i.active)

    @cached_property
    def passive(self) -> tuple[str, ...]:
        return tuple(i.name for i in self.interfaces if not i.active)

    def interface(self, name: str) -> Interface:
        for i in self.interfaces:
            if i.name == name:
                return i
        raise ScenarioError(
            f"{self.source}: unknown interface {name!r}; valid: "
            + ", ".join(i.name for i in self.interfaces)
        )

    @cached_property
    def initial_mode(self):
        """c_init, parsed from the file's ``initial.mode`` text form."""
        from common.modes import Mode

        return Mode.parse(self.initial_mode_text, self)


def scenario_names() -> list[str]:
    """Names of the scenario files shipped in ``scenarios/`` (or ``$LOCOMAN_SCENARIOS``)."""
    folder = Path(os.environ.get("LOCOMAN_SCENARIOS", SCENARIO_DIR))
    if not folder.is_dir():
        raise ScenarioError(f"LOCOMAN_SCENARIOS={folder}: no such directory")
    return sorted(p.stem for p in folder.glob("*.toml"))


def resolve(name_or_path: str | os.PathLike) -> Path:
    """A scenario name (``scenario1``) or a path to a ``.toml`` file -> the file's path."""
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        if not path.is_file():
            raise ScenarioError(f"{path}: no such scenario file")
        return path
    folder = Path(os.environ.get("LOCOMAN_SCENARIOS", SCENARIO_DIR))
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
    from common.scenario_schema import read_scenario

    try:
        table = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: not valid TOML: {exc}") from None
    scenario = read_scenario(Fields(table, source), text)
    try:
        scenario.initial_mode  # noqa: B018 - validates c_init against the interfaces
    except ModeError as exc:
        raise ScenarioError(f"{source}: initial.mode: {exc}") from None
    return scenario
