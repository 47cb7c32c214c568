"""Collision primitives of the G1 (spheres), the pair list, and the coal reference.

NumPy, pinocchio and coal only (no CasADi), so that checkers such as
``workers/validate`` stay independent of the symbolic model. The differentiable
CasADi distances of the same primitives are in ``common.robot.collision``.

Signed distance ``d`` [m]: > 0 apart, < 0 penetrating (minus penetration depth).
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin

from locoman.common.errors import ModelError


@dataclass(frozen=True)
class Sphere:
    """A robot collision sphere: centre [m] in the body frame ``frame``, radius [m]."""

    name: str
    frame: str
    center: tuple[float, float, float]
    radius: float
    group: str  # torso | left_leg | right_leg | left_arm | right_arm


@dataclass(frozen=True)
class Pair:
    """One signed-distance entry: ``kind`` and the two participants' names.

    ``a`` is a sphere name or an object sample ``object:<k>``; ``b`` is a sphere
    name, ``object``, ``table`` or ``floor``.
    """

    kind: str
    a: str
    b: str


# Hand-fitted from the link mesh bounds (see docs/model.md), left side; the right
# side mirrors y. (link, centre, radius, group); one row per sphere.
_LEFT = (
    ("left_hip_roll_link", (0.030, 0.0, -0.040), 0.060, "leg"),  # hip
    ("left_hip_yaw_link", (-0.005, 0.0, -0.035), 0.055, "leg"),  # thigh
    ("left_hip_yaw_link", (-0.035, 0.0, -0.105), 0.055, "leg"),
    ("left_hip_yaw_link", (-0.065, 0.0, -0.175), 0.055, "leg"),
    ("left_knee_link", (0.010, 0.0, -0.020), 0.050, "leg"),  # shin
    ("left_knee_link", (0.005, 0.0, -0.140), 0.045, "leg"),
    ("left_knee_link", (0.000, 0.0, -0.255), 0.045, "leg"),
    ("left_ankle_roll_link", (-0.036, 0.0, -0.003), 0.030, "leg"),  # foot; bottoms 2 mm
    ("left_ankle_roll_link", (0.038, 0.0, -0.003), 0.030, "leg"),  # above the sole
    ("left_ankle_roll_link", (0.112, 0.0, -0.003), 0.030, "leg"),
    ("left_shoulder_yaw_link", (0.005, 0.0, 0.000), 0.045, "arm"),  # upper arm
    ("left_shoulder_yaw_link", (0.005, 0.0, -0.080), 0.042, "arm"),
    ("left_elbow_link", (0.010, 0.0, -0.008), 0.037, "arm"),  # forearm
    ("left_elbow_link", (0.075, 0.0, -0.005), 0.033, "arm"),
    ("left_wrist_roll_link", (0.030, 0.0, 0.000), 0.032, "arm"),
    ("left_wrist_pitch_link", (0.030, 0.0, 0.000), 0.032, "arm"),
    ("left_rubber_hand", (0.035, -0.005, 0.010), 0.045, "arm"),  # hand (no URDF geometry)
    ("left_rubber_hand", (0.095, -0.015, 0.005), 0.045, "arm"),
)
_TORSO = (
    ("pelvis_contour_link", (0.0, 0.030, -0.090), 0.065),
    ("pelvis_contour_link", (0.0, -0.030, -0.090), 0.065),
    ("torso_link", (0.010, 0.0, 0.080), 0.090),
    ("torso_link", (0.010, 0.050, 0.210), 0.085),
    ("torso_link", (0.010, -0.050, 0.210), 0.085),
    ("head_link", (0.005, 0.0, 0.430), 0.090),
)


def _table() -> tuple[Sphere, ...]:
    out = []
    for k, (link, c, r) in enumerate(_TORSO):
        out.append(Sphere(f"torso_{k}", link, c, r, "torso"))
    for side, sy in (("left", 1.0), ("right", -1.0)):
        counts: dict[str, int] = {}
        for link, c, r, grp in _LEFT:
            part = {
                "hip_roll_link": "hip",
                "hip_yaw_link": "thigh",
                "knee_link": "shin",
                "ankle_roll_link": "foot",
            }.get(link.removeprefix("left_"), None) or {
                "shoulder_yaw_link": "upperarm",
                "rubber_hand": "hand",
            }.get(link.removeprefix("left_"), "forearm")
            k = counts.get(part, 0)
            counts[part] = k + 1
            out.append(
                Sphere(
                    f"{side}_{part}_{k}",
                    link.replace("left_", f"{side}_"),
                    (c[0], sy * c[1], c[2]),
                    r,
                    f"{side}_{grp}",
                )
            )
    return tuple(out)


#: All robot spheres (42).
SPHERES: tuple[Sphere, ...] = _table()

PAIR_KINDS = (
    "robot_object",
    "robot_table",
    "robot_floor",
    "arm_body",
    "arm_arm",
    "leg_leg",
    "object_table",
    "object_floor",
)


def robot_spheres(model: pin.Model) -> tuple[Sphere, ...]:
    """The spheres whose link frame exists in ``model`` (all of them for the G1)."""
    return tuple(s for s in SPHERES if model.existFrame(s.frame))


def box_samples(half) -> np.ndarray:
    """The 20 sample points (8 corners, 12 edge midpoints) of a box [m], box frame."""
    h = np.asarray(half, dtype=float)
    signs = np.array(list(itertools.product((-1, 1), repeat=3)), dtype=float)
    corners = signs * h
    edges = []
    for axis in range(3):
        for s in itertools.product((-1, 1), repeat=2):
            e = np.zeros(3)
            others = [i for i in range(3) if i != axis]
            e[others[0]], e[others[1]] = s[0] * h[others[0]], s[1] * h[others[1]]
            edges.append(e)
    return np.vstack([corners, np.array(edges)])


N_OBJECT_SAMPLES = 20


def collision_pairs(
    kinds: Iterable[str] = PAIR_KINDS, spheres: Sequence[Sphere] = SPHERES
) -> tuple[Pair, ...]:
    """Every pair of the requested ``kinds`` (see ``PAIR_KINDS``), in a fixed order.

    ``arm_body``: arm spheres vs torso and leg spheres, except each upper arm vs the
    torso (they overlap at the shoulder by construction). ``arm_arm``: left arm vs
    right arm. ``leg_leg``: left leg vs right leg (a swinging foot may not pass
    through the stance leg). ``object_table``/``object_floor``: the object's 20 / 8 sample points.
    """
    kinds = tuple(kinds)
    bad = [k for k in kinds if k not in PAIR_KINDS]
    if bad:
        raise ModelError(f"unknown collision pair kind(s) {bad}; valid: {list(PAIR_KINDS)}")
    out: list[Pair] = []
    arms = [s for s in spheres if s.group.endswith("_arm")]
    for kind in kinds:
        if kind in ("robot_object", "robot_table", "robot_floor"):
            b = kind.removeprefix("robot_")
            out += [Pair(kind, s.name, b) for s in spheres]
        elif kind == "arm_body":
            body = [s for s in spheres if s.group == "torso" or s.group.endswith("_leg")]
            for a in arms:
                for b in body:
                    if "upperarm" in a.name and b.group == "torso":
                        continue
                    out.append(Pair(kind, a.name, b.name))
        elif kind == "arm_arm":
            left = [s for s in arms if s.group == "left_arm"]
            right = [s for s in arms if s.group == "right_arm"]
            out += [Pair(kind, a.name, b.name) for a in left for b in right]
        elif kind == "leg_leg":
            left = [s for s in spheres if s.group == "left_leg"]
            right = [s for s in spheres if s.group == "right_leg"]
            out += [Pair(kind, a.name, b.name) for a in left for b in right]
        elif kind == "object_table":
            out += [Pair(kind, f"object:{k}", "table") for k in range(N_OBJECT_SAMPLES)]
        else:  # object_floor: corners only (exact for a plane)
            out += [Pair(kind, f"object:{k}", "floor") for k in range(8)]
    return tuple(out)


#: Sharpness k [1/m] of the collision soft minimum of problem (8)'s grouped rows.
SOFTMIN_K = 300.0
#: ε of the soft minimum: caps it at log(1/ε)/k ≈ 0.23 m.
SOFTMIN_EPS = 1e-30


def pair_groups(pairs: Sequence[Pair], spheres: Sequence[Sphere] = SPHERES) -> np.ndarray:
    """Group index per pair: (kind, group of a, group of b) in order of appearance."""
    group = {s.name: s.group for s in spheres}
    keys: dict[tuple, int] = {}
    out = []
    for pr in pairs:
        key = (pr.kind, group.get(pr.a, "object"), group.get(pr.b, pr.b))
        out.append(keys.setdefault(key, len(keys)))
    return np.array(out, dtype=int)


def group_softmin(d: np.ndarray, groups: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Problem (8)'s collision row per group [m]: −log(ε + Σ_j w_j exp(−k d_j)) / k over the
    group's pairs j (weights w_j ∈ {0, 1}: 0 exempts a pair touching by design). It never
    exceeds the group's smallest distance, so a configuration that keeps every row at the
    margin keeps every pair apart; several pairs near the margin pull it below."""
    terms = np.zeros(int(groups.max()) + 1)
    np.add.at(terms, groups, weights * np.exp(-SOFTMIN_K * np.asarray(d, dtype=float)))
    return -np.log(SOFTMIN_EPS + terms) / SOFTMIN_K


# ---------------------------------------------------------------------- coal checker
def _tf(R, p) -> coal.Transform3s:
    return coal.Transform3s(np.asarray(R, dtype=float), np.asarray(p, dtype=float))


def _coal_distance(g1, t1, g2, t2) -> float:
    req, res = coal.DistanceRequest(), coal.DistanceResult()
    req.enable_signed_distance = True
    return float(coal.distance(g1, t1, g2, t2, req, res))


def coal_distances(
    model: pin.Model,
    q,
    obj_pose,
    obj_half,
    table_center,
    table_half,
    pairs: Sequence[Pair],
    spheres: Sequence[Sphere] = SPHERES,
) -> np.ndarray:
    """The same distances as ``CollisionModel.distance_function`` [m], computed with
    pinocchio FK and ``coal.distance`` on coal Sphere / Box / Halfspace shapes
    (object samples are zero-radius spheres). No CasADi: the exact reference."""
    data = model.createData()
    pin.framesForwardKinematics(model, data, np.asarray(q, dtype=float))
    by_name = {s.name: s for s in spheres}
    pose = np.asarray(obj_pose, dtype=float)
    Ro = pin.Quaternion(pose[6], pose[3], pose[4], pose[5]).toRotationMatrix()
    obj = (coal.Box(*(2 * np.asarray(obj_half, dtype=float))), _tf(Ro, pose[:3]))
    table = (coal.Box(*(2 * np.asarray(table_half, dtype=float))), _tf(np.eye(3), table_center))
    floor = (coal.Halfspace(np.array([0.0, 0.0, 1.0]), 0.0), _tf(np.eye(3), np.zeros(3)))
    samples = box_samples(obj_half)

    def sphere(name):
        if name.startswith("object:"):
            return coal.Sphere(0.0), _tf(np.eye(3), pose[:3] + Ro @ samples[int(name[7:])])
        s = by_name[name]
        M = data.oMf[model.getFrameId(s.frame)]
        return coal.Sphere(s.radius), _tf(np.eye(3), M.act(np.array(s.center)))

    out = np.empty(len(pairs))
    for i, pr in enumerate(pairs):
        a = sphere(pr.a)
        b = {"object": obj, "table": table, "floor": floor}.get(pr.b) or sphere(pr.b)
        out[i] = _coal_distance(*a, *b)
    return out


def coal_box_distance(pose_a, half_a, pose_b, half_b) -> float:
    """Exact signed distance [m] between two boxes (poses: p [3] + quat x y z w)."""

    def tf(pose):
        pose = np.asarray(pose, dtype=float)
        R = pin.Quaternion(pose[6], pose[3], pose[4], pose[5]).toRotationMatrix()
        return _tf(R, pose[:3])

    a = coal.Box(*(2 * np.asarray(half_a, dtype=float)))
    b = coal.Box(*(2 * np.asarray(half_b, dtype=float)))
    return _coal_distance(a, tf(pose_a), b, tf(pose_b))
