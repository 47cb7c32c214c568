"""The scenario value types: an immutable, validated ``Scenario`` (paper Sec. II-B, Table I).

A scenario names the robot, the object (a box), the environment (floor, table),
the interfaces I with the active subset I^act, the allowed contacts per active
interface with their contact types Θ, the initial mode c_init, the goal (X_goal
and the discrete goal) and the search and solver settings. The file format is
documented key by key in the README. Units: [m], [kg], [rad], [s], [N]. Reading and
checking a file is ``common.scenario_files``; c_init is ``common.modes.initial_mode``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

from locoman.common.errors import ScenarioError

CONTACT_TYPES = ("stick", "slide")
BODIES = ("robot", "object", "floor", "table")
FACES = ("+x", "-x", "+y", "-y", "+z", "-z")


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


#: ``[search] expansion``: "full" tries every successor of a node before selection
#: descends below it (the paper's rule); "widening" is progressive widening: a node v
#: holds at most ⌈k·N(v)^α⌉ children (``coordinator.search.widening``).
EXPANSIONS = ("full", "widening")
#: ``[search] order``: the order in which a node's successors are tried. "random" is the
#: paper's (a seeded permutation of Γ(c_d)); "object" tries first the successors that
#: change how the object is supported, then those that change what touches it, then the
#: rest, each group in the same seeded random order (``coordinator.search.ordering``); "statics"
#: tries the goal modes first, then the switches that let a held object fly, then those
#: whose object contacts can carry its weight, last those that cannot (``common.statics``);
#: "stance" is "statics" with, in each group, the switches that leave the feet alone first.
ORDERS = ("random", "object", "statics", "stance")


#: ``[search] rules``: named rule sets; a file's own ``expansion`` / ``order`` /
#: ``goal_only_at_limit`` keys override its preset. "discovery" (the default) is what
#: finds the most behaviours on the shipped scenes (progressive widening, the "stance"
#: order, goal modes only at the depth limit); "paper" is the paper's Table II setting
#: (try every successor before descending, in a seeded random order, all of Γ at the
#: limit).
RULES: dict[str, dict[str, str | bool]] = {
    "discovery": {"expansion": "widening", "order": "stance", "goal_only_at_limit": True},
    "paper": {"expansion": "full", "order": "random", "goal_only_at_limit": False},
}
DEFAULT_RULES = "discovery"


@dataclass(frozen=True)
class SearchSettings:
    """MCTS settings (Sec. III-C): depth limit, β of eq. (17), iterations, Γ's max_changes,
    the expansion rule with progressive widening's k and α, and the successor order
    (checked on construction)."""

    depth: int
    beta: float
    iterations: int
    max_changes: int
    seed: int
    expansion: str = "full"  # one of EXPANSIONS
    widening_k: float = 1.0
    widening_alpha: float = 0.5
    order: str = "random"  # one of ORDERS
    #: true: a node one step above the depth limit tries only its goal-mode successors (a
    #: child at the limit that is not a goal mode can never reach the goal); false (the
    #: default, the paper's rule): all of Γ
    goal_only_at_limit: bool = False
    #: the preset (``RULES``) the file named, or "custom" when its keys differ from it
    rules: str = "paper"
    #: at most this many expansions in flight at once (selections made on statistics that
    #: the in-flight results have not yet updated); 0 (the default): ``auto_in_flight``
    max_in_flight: int = 0

    def __post_init__(self) -> None:
        if self.rules not in (*RULES, "custom"):
            raise ScenarioError(
                f"search.rules: unknown value {self.rules!r}; valid: " + ", ".join(RULES)
            )
        if not isinstance(self.goal_only_at_limit, bool):
            raise ScenarioError(
                f"search.goal_only_at_limit: must be true or false, got {self.goal_only_at_limit!r}"
            )
        if self.order not in ORDERS:
            raise ScenarioError(
                f"search.order: unknown value {self.order!r}; valid: " + ", ".join(ORDERS)
            )
        if self.expansion not in EXPANSIONS:
            raise ScenarioError(
                f"search.expansion: unknown value {self.expansion!r}; valid: "
                + ", ".join(EXPANSIONS)
            )
        cap = self.max_in_flight
        if not (isinstance(cap, int) and not isinstance(cap, bool) and cap >= 0):
            raise ScenarioError(f"search.max_in_flight: must be an integer >= 0, got {cap!r}")
        k, alpha = self.widening_k, self.widening_alpha
        if not (_finite(k) and k > 0):
            raise ScenarioError(f"search.widening_k: must be a number > 0, got {k!r}")
        if not (_finite(alpha) and 0 < alpha < 1):
            raise ScenarioError(
                f"search.widening_alpha: must be a number with 0 < α < 1, got {alpha!r}"
            )


#: the automatic in-flight cap is one eighth of the run's iteration budget, at least
#: ``MIN_IN_FLIGHT``: measured on scenario 1 (250 iterations) by trace replay, 32
#: expansions in flight still find as many solutions as 1–8 do, 128 find half
IN_FLIGHT_SHARE = 8
MIN_IN_FLIGHT = 4


def auto_in_flight(budget: int) -> int:
    """The in-flight cap of a run of ``budget`` iterations when ``max_in_flight = 0``."""
    return max(MIN_IN_FLIGHT, math.ceil(budget / IN_FLIGHT_SHARE))


def _finite(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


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
    #: refuse a depth ≥ 2 prefix whose last configuration alone is infeasible
    #: (``workers.kinematic.relaxed``) before the joint solve
    relaxed_check: bool = True
    #: refuse a prefix with a mode whose object contacts cannot carry its weight, or whose
    #: object leaves its support with nothing on it (``common.statics``), before any solve
    statics_check: bool = True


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
    nlp_solver: str = "adaptive"  # one of TRAJOPT_NLP_SOLVERS


#: ``[solver.trajopt] nlp_solver``: "adaptive" runs IPOPT with the adaptive barrier rule
#: and falls back to "ipopt" (the monotone barrier rule: the reference) when it ends
#: without a verdict (``workers.trajopt.nlp_solvers``).
TRAJOPT_NLP_SOLVERS = ("adaptive", "ipopt")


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

    @cached_property
    def goal_on_table(self) -> bool:
        """Whether the goal surface is the tabletop (else the floor)."""
        return self.goal is not None and self.interface(self.goal.partner).body == "table"

    @cached_property
    def goal_height(self) -> float:
        """Height [m] of the goal surface: the tabletop, or the floor (z = 0)."""
        return self.table.top if self.goal_on_table else 0.0

    def interface(self, name: str) -> Interface:
        for i in self.interfaces:
            if i.name == name:
                return i
        raise ScenarioError(
            f"{self.source}: unknown interface {name!r}; valid: "
            + ", ".join(i.name for i in self.interfaces)
        )


def scene_summary(scenario: Scenario) -> dict:
    """The scene's figures ``locoman scenario show`` prints: the box (size [m], mass [kg],
    initial centre [m]), the table (top height [m], centre, footprint [m]) and the goal
    region X_goal (partner, x and y ranges of the box centre [m])."""
    box, table, goal = scenario.box, scenario.table, scenario.goal
    return {
        "box": {
            "size_m": list(box.size),
            "mass_kg": box.mass,
            "initial_position_m": list(box.initial_position),
        },
        "table": {
            "top_m": table.top,
            "center_xy_m": list(table.center_xy),
            "footprint_m": list(table.size[:2]),
        },
        "goal": None
        if goal is None
        else {
            "interface": goal.interface,
            "partner": goal.partner,
            "region_x_m": list(goal.region_x),
            "region_y_m": list(goal.region_y),
        },
    }
