"""Checks at the door: is a scene physically possible before any solver time is spent?

A scenario file can be valid TOML with valid keys and still describe a scene no
solve can ever pass: a box inside the standing robot's foot, a table edge through
its hand, a goal region off the tabletop, a face too small for a palm. Problem (8)
fixes q_0 = x_init, so such a scene makes every successor infeasible and the search
ends with nothing said. ``inspect`` runs these checks on x_init (pinocchio FK and
coal distances, the validator's own primitives, in well under a second):

* ``clearance``: x_init satisfies problem (8)'s own collision rows: in every group of
  pairs not touching by design in c_init (a limb against the box, the table or the
  floor, an arm against the body, the box against the table) the soft minimum keeps
  ``solver.kinematic.collision_margin`` — so one pair below the margin fails, and so do
  several pairs just above it — and the exact box–table distance keeps it too; the
  closest pair of a failing group is named with its distance;
* ``contacts``: every contact of c_init holds at x_init (the box rests on what
  c_init puts it on, the soles lie flat on the floor), and robot and box each
  touch something;
* ``joint_limits``: the standing posture is inside the joint limits;
* ``goal_region``: the goal region lies on the goal surface and the box's goal face
  fits in it (at its initial yaw or turned by 90°);
* ``palm_patch``: every box face a robot patch may touch holds that patch shrunk by
  the contact margin (``common.contact_rules.patch_limits``);
* ``footprint``: the table does not overlap the standing robot's footprint.

A warning, not an error (``reach``, ``common.reach``): a goal a lift cannot reach.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from locoman.common.contact_rules import exempt_pairs, touching
from locoman.common.errors import ScenarioError
from locoman.common.geometry import fixed_surface, object_surface, passive_patch, table_box
from locoman.common.initial_state import initial_configuration
from locoman.common.modes import initial_mode
from locoman.common.reach import fit_region, goal_face, lift_reach
from locoman.common.robot import coal_distances, collision_pairs, load_robot
from locoman.common.robot.primitives import coal_box_distance, group_softmin, pair_groups
from locoman.common.scenario import Scenario

CHECKS = ("clearance", "contacts", "joint_limits", "goal_region", "palm_patch", "footprint")
WARNINGS = ("reach",)
#: How far [m] an x_init contact may sit off its partner's plane (0.1 mm).
CONTACT_GAP = 1e-4
#: How far [rad] an x_init contact's normals may be from opposed.
CONTACT_ANGLE = 1e-3


@dataclass(frozen=True)
class Finding:
    """One failed check: its name (``CHECKS`` / ``WARNINGS``) and a one-line message."""

    check: str
    message: str


@dataclass(frozen=True)
class DoorReport:
    """What the door said of a scenario: errors refuse it, warnings only inform."""

    source: str
    errors: tuple[Finding, ...]
    warnings: tuple[Finding, ...]
    reach: dict[str, float] = field(default_factory=dict)  # hand → reach [m]

    @property
    def ok(self) -> bool:
        return not self.errors

    def lines(self) -> list[str]:
        """``error: FILE: check: message`` / ``warning: …``, one line per finding."""
        return [f"error: {self.source}: {f.check}: {f.message}" for f in self.errors] + [
            f"warning: {self.source}: {f.check}: {f.message}" for f in self.warnings
        ]

    def require(self) -> DoorReport:
        """Raise ``ScenarioError`` (one line: the first error, and how many more) if refused."""
        if self.errors:
            first = self.errors[0]
            more = len(self.errors) - 1
            tail = f" (+{more} more: locoman scenario check {self.source})" if more else ""
            raise ScenarioError(f"{self.source}: {first.check}: {first.message}{tail}")
        return self


def _mm(d: float) -> str:
    return f"{d * 1e3:.1f} mm"


def _gap(d: float) -> str:
    """A signed distance [m] in words: ``3.2 mm apart`` / ``1.3 mm inside``."""
    return f"{-d * 1e3:.1f} mm inside" if d < 0 else f"{_mm(d)} apart"


def _name(part: str) -> str:
    return "box" if part.startswith("object") else part


def inspect(scenario: Scenario) -> DoorReport:
    """Every check on ``scenario`` at x_init; never raises for a physically bad scene."""
    robot = load_robot(scenario.robot.locked_joints)
    q, pose = initial_configuration(scenario)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    c0 = initial_mode(scenario)
    errors: list[Finding] = []
    errors += _clearance(scenario, robot, q, pose, c0)
    errors += _contacts(scenario, robot, data, pose, c0)
    errors += _joint_limits(robot, q)
    errors += _goal_region(scenario)
    errors += _palm_patches(scenario)
    errors += _footprint(scenario, robot, data)
    reach, messages = lift_reach(scenario, robot, data)
    warnings = [Finding("reach", m) for m in messages]
    return DoorReport(scenario.source, tuple(errors), tuple(warnings), reach)


def _clearance(scenario, robot, q, pose, c0) -> list[Finding]:
    """Problem (8)'s collision rows at x_init: every group's soft minimum over the pairs not
    touching by design in c_init at least the margin (a pair below it, or several pairs
    just above it, fail), and the exact box–table distance unless the box is on the table."""
    margin = scenario.kinematic.collision_margin
    pairs = collision_pairs(spheres=robot.collision)
    live = ~exempt_pairs(scenario, robot, pairs, touching(c0, c0))
    center, half = table_box(scenario)
    box_half = np.asarray(scenario.box.size) / 2
    d = coal_distances(robot.model, q, pose, box_half, center, half, pairs, robot.collision)
    groups = pair_groups(pairs, robot.collision)
    rows = group_softmin(d, groups, live.astype(float))
    out = []
    for g in np.flatnonzero(rows < margin - 1e-9):  # a scene built exactly at the margin passes
        members = np.flatnonzero((groups == g) & live)
        j = members[np.argmin(d[members])]
        pr, dist = pairs[j], float(d[j])
        near = int(np.sum(d[members] < margin + 0.01))
        group = f" ({near} pairs of its group within 1 cm of the margin)" if near > 1 else ""
        out.append(
            Finding(
                "clearance",
                f"at x_init {_name(pr.a)} vs {_name(pr.b)} is {_gap(dist)}{group}: problem (8)'s "
                f"collision row is {_mm(float(rows[g]))}, below the collision margin "
                f"{_mm(margin)} (solver.kinematic.collision_margin)",
            )
        )
    on_table = any(scenario.interface(p).body == "table" for _, p in touching(c0, c0))
    if not on_table:
        table_pose = np.concatenate([center, [0.0, 0.0, 0.0, 1.0]])
        dist = coal_box_distance(pose, box_half, table_pose, half)
        if dist < margin - 1e-9:
            out.append(
                Finding(
                    "clearance",
                    f"at x_init box vs table is {_gap(dist)} (exact), below the collision margin "
                    f"{_mm(margin)} (solver.kinematic.collision_margin)",
                )
            )
    return out


def _frame(scenario, robot, data, pose, name):
    """World frame (p [m], R) of interface ``name`` at x_init."""
    iface = scenario.interface(name)
    if iface.body == "robot":
        M = data.oMf[robot.model.getFrameId(iface.frame)]
        return M.translation.copy(), M.rotation.copy()
    if iface.body == "object":
        return object_surface(scenario, iface, pose)
    return fixed_surface(scenario, iface)


def _contacts(scenario, robot, data, pose, c0) -> list[Finding]:
    out = []
    for s in c0.states:
        if s.free:
            continue
        pa, Ra = _frame(scenario, robot, data, pose, s.interface)
        pp, Rp = _frame(scenario, robot, data, pose, s.partner)
        gap = float(Rp[:, 2] @ (pa - pp))
        angle = float(np.arccos(np.clip(-Ra[:, 2] @ Rp[:, 2], -1.0, 1.0)))
        local = Rp.T @ (pa - pp)
        hx, hy = passive_patch(scenario, scenario.interface(s.partner))
        where = f"c_init puts {s.interface} on {s.partner}"
        if abs(gap) > CONTACT_GAP:
            side = "above" if gap > 0 else "inside"
            out.append(
                Finding("contacts", f"{where} but at x_init it is {_mm(abs(gap))} {side} it")
            )
        elif angle > CONTACT_ANGLE:
            out.append(
                Finding("contacts", f"{where} but their normals are {np.degrees(angle):.1f}° apart")
            )
        elif abs(local[0]) > hx or abs(local[1]) > hy:
            out.append(Finding("contacts", f"{where} but at x_init it is off {s.partner}'s edge"))
    for body in ("robot", "object"):
        names = [i.name for i in scenario.interfaces if i.active and i.body == body]
        if names and all(c0[n].free for n in names):
            what = "the robot" if body == "robot" else "the box"
            out.append(
                Finding("contacts", f"in c_init {what} touches nothing ({', '.join(names)} free)")
            )
    return out


def _joint_limits(robot, q) -> list[Finding]:
    model = robot.model
    out = []
    for j in range(2, model.njoints):
        i = model.joints[j].idx_q
        lo, hi = model.lowerPositionLimit[i], model.upperPositionLimit[i]
        if not lo <= q[i] <= hi:
            out.append(
                Finding(
                    "joint_limits",
                    f"{model.names[j]} = {q[i]:.4g} rad at x_init, outside [{lo:.4g}, {hi:.4g}]",
                )
            )
    return out


def _goal_region(scenario) -> list[Finding]:
    goal = scenario.goal
    if goal is None:
        return []
    partner = scenario.interface(goal.partner)
    if partner.body == "floor":
        return []
    if partner.face != "+z":
        return [
            Finding(
                "goal_region",
                f"goal.partner {partner.name} is the table's {partner.face} face; "
                "a box rests only on +z",
            )
        ]
    center, half = table_box(scenario)
    top_x = (center[0] - half[0], center[0] + half[0])
    top_y = (center[1] - half[1], center[1] + half[1])
    out = []
    for axis, region, top in (("x", goal.region_x, top_x), ("y", goal.region_y, top_y)):
        if region[0] < top[0] - 1e-9 or region[1] > top[1] + 1e-9:
            out.append(
                Finding(
                    "goal_region",
                    f"goal.region_{axis} [{region[0]:.3g}, {region[1]:.3g}] m reaches beyond the "
                    f"tabletop ({axis} in [{top[0]:.3g}, {top[1]:.3g}] m)",
                )
            )
    if not out and not fit_region(scenario):
        hx, hy, _ = goal_face(scenario)
        out.append(
            Finding(
                "goal_region",
                f"the box's {2 * hx:.3g} x {2 * hy:.3g} m goal face fits nowhere on the tabletop "
                "with its centre in the goal region",
            )
        )
    return out


def _palm_patches(scenario) -> list[Finding]:
    margin = scenario.kinematic.contact_margin
    out = []
    for name in scenario.active:
        own = scenario.interface(name)
        if own.body != "robot" or own.patch is None:
            continue
        for partner, _ in dict.fromkeys(scenario.allowed[name]):
            p = scenario.interface(partner)
            if p.body != "object":
                continue
            need = margin + float(np.hypot(*own.patch))
            hx, hy = passive_patch(scenario, p)
            if min(hx, hy) < need:
                out.append(
                    Finding(
                        "palm_patch",
                        f"{partner} ({p.face} face, half extents {hx:.3g} x {hy:.3g} m) cannot "
                        f"take {name}'s patch: each half extent must be >= {need:.3g} m (patch "
                        f"circumradius {np.hypot(*own.patch):.3g} + contact margin {margin:.3g})",
                    )
                )
    return out


def _footprint(scenario, robot, data) -> list[Finding]:
    corners = []
    for name in scenario.active:
        iface = scenario.interface(name)
        if iface.body != "robot" or "foot" not in name:
            continue
        M = data.oMf[robot.model.getFrameId(iface.frame)]
        hx, hy = iface.patch
        for sx in (-hx, hx):
            for sy in (-hy, hy):
                corners.append(M.act(np.array([sx, sy, 0.0]))[:2])
    if not corners:
        return []
    yaw = scenario.robot.base_yaw
    R = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
    local = np.array(corners) @ R  # rows: corners in the robot's heading frame
    lo, hi = local.min(axis=0), local.max(axis=0)
    mid = R @ ((lo + hi) / 2)
    foot_pose = np.array([mid[0], mid[1], 0.0005, 0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2)])
    foot_half = np.array([*((hi - lo) / 2), 0.0005])
    center, half = table_box(scenario)
    table_pose = np.concatenate([center, [0.0, 0.0, 0.0, 1.0]])
    gap = coal_box_distance(foot_pose, foot_half, table_pose, half)
    if gap < scenario.kinematic.collision_margin:
        return [
            Finding(
                "footprint",
                f"the table is {_mm(gap)} from the standing robot's footprint "
                f"({2 * foot_half[0]:.3g} x {2 * foot_half[1]:.3g} m around the soles), below "
                f"the collision margin {_mm(scenario.kinematic.collision_margin)}",
            )
        ]
    return []


def check_scenario(scenario: Scenario) -> DoorReport:
    """``inspect`` and refuse (``ScenarioError``, one line) a scene that fails a check."""
    return inspect(scenario).require()


def load_checked(name_or_path) -> Scenario:
    """``load_scenario`` and the door: what ``kin`` and ``trajopt`` solve on."""
    from locoman.common.scenario_files import load_scenario

    scenario = load_scenario(name_or_path)
    check_scenario(scenario)
    return scenario
