"""The reach of a lift: can the robot set the box on the goal surface with its palms?

A warning, not an error (``reach``): a goal a lift cannot reach, with the reach used.
The estimate: the robot may step to the table's edge (its pelvis ``STANCE_OFF_TABLE``
outside the footprint) but not rise (the legs are straight when standing), and the
palms hold the box as low on its faces as the patch allows; a lift needs a palm within
pelvis → shoulder → elbow → palm (segment lengths added, 0.77 m) of the pelvis. It
matches the searches: lifts are found onto a 1.4 m table (standing on one leg, leaning),
none onto 1.5 m or 1.6 m (0.80 m, 0.89 m from the pelvis). A box on the floor is always
within a squat's reach, so x_init gets no reach check.
"""

from __future__ import annotations

import numpy as np

from locoman.common.contact_rules import patch_limits
from locoman.common.geometry import face_frame, table_box
from locoman.common.scenario import Scenario

#: How far [m] outside the table's footprint the pelvis stands when the robot steps to
#: the table: the toes (0.14 m ahead of the pelvis) keep the collision margin.
STANCE_OFF_TABLE = 0.15
#: The links whose segment lengths make the reach of each hand (pelvis first).
ARM_CHAIN = ("pelvis", "{side}_shoulder_pitch_link", "{side}_elbow_link", "{side}_palm")


def goal_face(scenario) -> tuple[float, float, float]:
    """Half extents [m] of the box's goal face (x, y in the world at the box's initial
    yaw, rounded to the face's own axes) and the box's half height above it."""
    goal = scenario.goal
    iface = scenario.interface(goal.interface)
    half = np.asarray(scenario.box.size) / 2
    origin, _, (hx, hy) = face_frame(iface.face, half)
    return hx, hy, float(np.linalg.norm(origin))


def goal_centre_z(scenario) -> float:
    """Height [m] of the box centre resting on the goal surface by its goal face."""
    return scenario.goal_height + goal_face(scenario)[2]


def fit_region(scenario) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """The parts [m] of the goal region where the box's goal face lies wholly on the goal
    surface, at its initial yaw and turned by 90° (empty: it fits nowhere)."""
    goal = scenario.goal
    partner = scenario.interface(goal.partner)
    hx, hy, _ = goal_face(scenario)
    if partner.body == "floor":
        return [(goal.region_x, goal.region_y)]
    center, half = table_box(scenario)
    out = []
    for ex, ey in ((hx, hy), (hy, hx)):
        x = (
            max(goal.region_x[0], center[0] - half[0] + ex),
            min(goal.region_x[1], center[0] + half[0] - ex),
        )
        y = (
            max(goal.region_y[0], center[1] - half[1] + ey),
            min(goal.region_y[1], center[1] + half[1] - ey),
        )
        if x[0] <= x[1] and y[0] <= y[1]:
            out.append((x, y))
    return out


def lift_reach(scenario: Scenario, robot, data) -> tuple[dict[str, float], list]:
    """(hand → reach [m], messages): one message when no part of the goal region is
    within the estimate's reach; ``data`` holds the FK of x_init."""
    model = robot.model
    reach: dict[str, float] = {}
    for side in ("left", "right"):
        points = [data.oMf[model.getFrameId(f.format(side=side))].translation for f in ARM_CHAIN]
        reach[side] = float(
            sum(np.linalg.norm(b - a) for a, b in zip(points[:-1], points[1:], strict=True))
        )
    pelvis = data.oMf[model.getFrameId(ARM_CHAIN[0])].translation
    goal, hands = scenario.goal, _hand_faces(scenario)
    if not hands or goal is None or scenario.interface(goal.partner).body != "table":
        return reach, []
    regions = fit_region(scenario)
    if not regions:
        return reach, []
    lift = scenario.table.top + goal_face(scenario)[2]  # box centre height on the top [m]
    base = np.asarray(scenario.robot.base_xy, dtype=float)
    center, half = table_box(scenario)
    keep_off = half[:2] + STANCE_OFF_TABLE  # the pelvis stays this far outside the table [m]
    best = None  # the region part whose worst-off hand is nearest to reaching
    for x, y in regions:
        box = np.array([np.clip(base[0], *x), np.clip(base[1], *y), lift])
        worst = None
        for hand, partner in hands:
            palm = _lowest_palm(scenario, hand, partner, box, base)
            rel = palm[:2] - center[:2]
            stand = palm[:2].copy()
            if np.all(np.abs(rel) < keep_off):  # above the table: step to its nearest edge
                axis = int(np.argmin(keep_off - np.abs(rel)))
                stand[axis] = center[axis] + np.sign(rel[axis] or -1.0) * keep_off[axis]
            d = float(np.hypot(np.linalg.norm(palm[:2] - stand), palm[2] - pelvis[2]))
            r = reach[hand.split("_")[0]]
            if worst is None or d - r > worst[0] - worst[2]:
                worst = (d, hand, r)
        if worst[0] <= worst[2]:
            return reach, []  # this part of the region is within reach
        if best is None or worst[0] - worst[2] < best[0] - best[2]:
            best = worst
    d, hand, r = best
    return reach, [
        (
            f"a lift is out of reach: to set the box on the {scenario.table.top:.2f} m top "
            f"{hand} would be {d:.2f} m from the pelvis, the robot reaches {r:.2f} m "
            "(pelvis-shoulder-elbow-palm, standing at the table's edge); the box must be thrown"
        )
    ]


def _lowest_palm(scenario, hand, partner, box_center, toward) -> np.ndarray:
    """The palm contact point [m] on ``partner`` (a box face, the box at ``box_center`` with
    its initial yaw) lowest on the face and nearest ``toward`` (xy) along it, inside the
    patch the kinematic check allows (``common.contact_rules.patch_limits``)."""
    yaw = scenario.box.initial_yaw
    Rz = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
    origin, R, _ = face_frame(scenario.interface(partner).face, np.asarray(scenario.box.size) / 2)
    point = box_center + Rz @ origin
    limits = patch_limits(scenario, hand, partner)
    for k in range(2):
        axis = Rz @ R[:, k]  # a tangent of the face in the world
        if abs(axis[2]) > 0.5:  # the vertical one: as low as the patch allows
            point = point - np.sign(axis[2]) * limits[k] * axis
        else:  # the horizontal one: towards the robot
            step = np.clip((np.append(toward, point[2]) - point) @ axis, -limits[k], limits[k])
            point = point + step * axis
    return point


def _hand_faces(scenario) -> list[tuple[str, str]]:
    """(robot interface, box interface) of every palm contact the scenario allows."""
    out = []
    for name in scenario.active:
        own = scenario.interface(name)
        if own.body != "robot" or not own.frame.endswith("palm"):
            continue
        for partner, _ in dict.fromkeys(scenario.allowed[name]):
            p = scenario.interface(partner)
            if p.body == "object":
                out.append((name, partner))
    return out
