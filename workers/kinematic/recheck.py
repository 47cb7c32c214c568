"""Independent re-check of a solution of problem (8) with pinocchio numerics and coal.

Nothing here uses the CasADi model: frames come from ``pinocchio.framesForwardKinematics``,
distances from ``coal`` (``common.robot.coal_distances``). The same rules
(``common.contact_rules``) decide what must hold; the verdict is the worst residual
of every check against the tolerance.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from locoman.common.contact_rules import (
    consist_on,
    contacts_at,
    exempt_pairs,
    patch_limits,
    touching,
)
from locoman.common.geometry import fixed_surface, object_surface, quat_to_matrix, table_box
from locoman.common.modes import Prefix
from locoman.common.robot import RobotModel, coal_distances, collision_pairs
from locoman.common.robot.primitives import box_samples
from locoman.common.roles import object_contacts
from locoman.common.scenario import Scenario

#: Re-check tolerances: positions [m], rotations [rad], unit norms [-].
TOL_POS = 1e-4
TOL_ROT = 1e-3
TOL_LIMIT = 1e-6
#: A pair whose distance lower bound exceeds the margin by this much skips coal [m].
PREFILTER_SLACK = 0.02


@dataclass
class Recheck:
    """Worst residual per check; ``ok`` when every one is within its tolerance."""

    residuals: dict[str, float] = field(default_factory=dict)
    failures: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.failures

    @property
    def max_violation(self) -> float:
        return max(self.residuals.values(), default=0.0)

    def record(self, name: str, value: float, tol: float, where: str) -> None:
        value = float(value)
        if value > self.residuals.get(name, -np.inf):
            self.residuals[name] = value
        if not np.isfinite(value) or value > tol:
            self.failures.append(f"{name} {value:.3g} > {tol:g} at {where}")


def _surfaces(scenario: Scenario, robot: RobotModel, q, obj) -> dict[str, tuple]:
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    out = {}
    for iface in scenario.interfaces:
        if iface.body == "robot":
            M = data.oMf[robot.model.getFrameId(iface.frame)]
            out[iface.name] = (M.translation.copy(), M.rotation.copy())
        elif iface.body == "object":
            out[iface.name] = object_surface(scenario, iface, obj)
        else:
            out[iface.name] = fixed_surface(scenario, iface)
    return out


def _rel(a, p):
    (pa, Ra), (pp, Rp) = a, p
    return Rp.T @ (pa - pp), Rp.T @ Ra


def _rot_angle(Ra, Rb) -> float:
    c = (np.trace(Ra.T @ Rb) - 1) / 2
    return float(np.arccos(np.clip(c, -1.0, 1.0)))


def recheck(
    scenario: Scenario,
    robot: RobotModel,
    prefix: Prefix,
    configs: list[tuple],
    margin: float,
    start: int = 1,
) -> Recheck:
    """Check configurations q_start..q_D (with object poses) against (8)-(9) numerically.

    Every check of q_i involves only q_{i-1}, q_i and the modes c_{i-1}, c_i (the
    unlaunched-flight rule q_{i-1} → q_i as well), so ``start = D`` checks just what a
    child adds to a parent whose q_1..q_{D-1} were re-checked when it entered the tree.
    """
    if not 1 <= start <= max(len(configs) - 1, 1):
        raise ValueError(f"start must be in 1..{len(configs) - 1}, got {start}")
    out = Recheck()
    model = robot.model
    pairs = _pairs(robot)
    tc, th = table_box(scenario)
    half = np.asarray(scenario.box.size) / 2
    surf = {i: _surfaces(scenario, robot, *configs[i]) for i in range(start - 1, len(configs))}
    for i in range(start, len(configs)):
        q, obj = configs[i]
        prev, cur = prefix.modes[i - 1], prefix.modes[i]
        where = f"q_{i}"
        out.record("quaternion_norm", abs(np.linalg.norm(q[3:7]) - 1), TOL_LIMIT, where)
        out.record("object_quaternion_norm", abs(np.linalg.norm(obj[3:7]) - 1), TOL_LIMIT, where)
        over = np.maximum(
            q[7:] - model.upperPositionLimit[7:], model.lowerPositionLimit[7:] - q[7:]
        )
        out.record("joint_limits", max(over.max(), 0.0), TOL_LIMIT, where)
        for name, partner in contacts_at(prev, cur):
            pa, Ra = surf[i][name]
            pp, Rp = surf[i][partner]
            d, n = Rp.T @ (pa - pp), Rp.T @ Ra[:, 2]
            lx, ly = patch_limits(scenario, name, partner)
            out.record("contact_distance", abs(d[2]), TOL_POS, f"{where} {name}")
            out.record(
                "contact_normal",
                float(np.hypot(n[0], n[1])) + max(n[2] + 0.5, 0),
                TOL_ROT,
                f"{where} {name}",
            )
            out.record(
                "contact_patch",
                max(abs(d[0]) - lx, abs(d[1]) - ly, 0.0),
                TOL_POS,
                f"{where} {name}",
            )
        for s in prev.states:
            if s.free or not consist_on(prev, s.interface, s.partner):
                continue
            pa, Ra = _rel(surf[i - 1][s.interface], surf[i - 1][s.partner])
            pb, Rb = _rel(surf[i][s.interface], surf[i][s.partner])
            out.record(
                "consistency_position", np.linalg.norm(pb - pa), TOL_POS, f"{where} {s.interface}"
            )
            out.record(
                "consistency_rotation", _rot_angle(Ra, Rb), TOL_ROT, f"{where} {s.interface}"
            )
        mask = exempt_pairs(scenario, robot, pairs, touching(prev, cur))
        live = [pr for pr, m in zip(pairs, mask, strict=True) if not m]
        d, name = _closest(robot, q, obj, half, tc, th, live, margin + PREFILTER_SLACK)
        out.record("collision_margin", margin - d, TOL_POS, f"{where} {name}")
    _unlaunched_flights(scenario, prefix, configs, out, start)
    _unpushed_slides(scenario, prefix, configs, out, start)
    return out


@functools.lru_cache(maxsize=8)
def _sphere_pairs(spheres: tuple) -> tuple:
    return collision_pairs(spheres=spheres)


def _pairs(robot: RobotModel) -> tuple:
    """``collision_pairs`` of the robot's spheres (computed once per sphere set)."""
    return _sphere_pairs(tuple(robot.collision))


def _lower_bounds(robot: RobotModel, q, obj, half, tc, th, pairs) -> np.ndarray:
    """A lower bound [m] on every pair's distance from pinocchio FK: exact for
    sphere-sphere and sphere-floor, ``|c - box centre| - r - |half|`` against a box."""
    model, data = robot.model, robot.model.createData()
    pin.framesForwardKinematics(model, data, np.asarray(q, dtype=float))
    names = [s.name for s in robot.collision]
    centres = [data.oMf[model.getFrameId(s.frame)].act(np.array(s.center)) for s in robot.collision]
    samples = obj[:3] + box_samples(half) @ quat_to_matrix(obj[3:7]).T
    names += [f"object:{k}" for k in range(len(samples))]
    centres = np.vstack([*centres, samples])
    radii = np.array([s.radius for s in robot.collision] + [0.0] * len(samples))
    index = {n: i for i, n in enumerate(names)}
    fixed = {"floor": -1, "object": -2, "table": -3}
    ia = np.array([index[pr.a] for pr in pairs], dtype=int)
    ib = np.array([fixed.get(pr.b, index.get(pr.b, 0)) for pr in pairs], dtype=int)
    ca, ra = centres[ia], radii[ia]
    sphere = ib >= 0
    other = np.where(sphere[:, None], centres[np.maximum(ib, 0)], 0.0)
    other[ib == -2], other[ib == -3] = obj[:3], tc
    rb = np.select(
        [sphere, ib == -2, ib == -3],
        [radii[np.maximum(ib, 0)], np.linalg.norm(half), np.linalg.norm(th)],
        0.0,
    )
    lb = np.linalg.norm(ca - other, axis=1) - ra - rb
    return np.where(ib == -1, ca[:, 2] - ra, lb)


def _closest(robot: RobotModel, q, obj, half, tc, th, pairs, near: float) -> tuple[float, str]:
    """The smallest pair distance [m] and its pair: coal for every pair whose lower
    bound is below ``near`` [m]; the others are farther than ``near`` anyway."""
    obj = np.asarray(obj, dtype=float)
    lb = _lower_bounds(robot, q, obj, half, tc, th, pairs)
    close = [pr for pr, b in zip(pairs, lb, strict=True) if b < near]
    if not close:
        k = int(np.argmin(lb))
        return float(lb[k]), f"{pairs[k].a}-{pairs[k].b} (lower bound)"
    d = coal_distances(robot.model, q, obj, half, tc, th, close, robot.collision)
    k = int(np.argmin(d))
    return float(d[k]), f"{close[k].a}-{close[k].b}"


def _unlaunched_flights(
    scenario: Scenario, prefix: Prefix, configs, out: Recheck, start: int = 1
) -> None:
    """A box nothing launched can only fall: if in c_{i−1} it rests on a support and
    either nothing of the robot touches it or it *sticks* to the support (a static
    surface: stick means no relative motion, so whatever pushes on it, it is at rest at
    the switch), and nothing touches it in c_i, it is at rest at q_i, so from q_i to
    q_{i+1} it moves straight down (a necessary condition of the dynamics that problem
    (8) leaves out; our addition, it keeps "the box floats onto the table" prefixes
    from reaching the trajectory optimisation). A palm on a box that *slides* on its
    support can push it sideways, so that case is left to problem (10)."""
    for i in range(max(start - 1, 1), min(len(configs) - 1, prefix.depth)):
        if not object_contacts(prefix.modes[i - 1], scenario).rests:
            continue
        if object_contacts(prefix.modes[i], scenario).faces:
            continue
        p0, p1 = np.asarray(configs[i][1][:3]), np.asarray(configs[i + 1][1][:3])
        out.record(
            "unlaunched_flight",
            max(p1[2] - p0[2], np.linalg.norm(p1[:2] - p0[:2])),
            TOL_POS,
            f"q_{i}->q_{i + 1}",
        )


def _unpushed_slides(
    scenario: Scenario, prefix: Prefix, configs, out: Recheck, start: int = 1
) -> None:
    """A box nothing pushes cannot start sliding: if in c_{i−1} it rests on a support
    (``_unlaunched_flights``' rule) and in c_i it only *slides* on its supports with
    nothing of the robot on it, the only horizontal force on it is sliding friction,
    which opposes a slip and cannot start one, so it is where it was from q_i to q_{i+1}
    (the supports are level). A necessary condition of the dynamics (our addition, like
    the unlaunched flight): without it problem (8) lets a lone box slide into X_goal."""
    for i in range(max(start - 1, 1), min(len(configs) - 1, prefix.depth)):
        if not object_contacts(prefix.modes[i - 1], scenario).rests:
            continue
        now = object_contacts(prefix.modes[i], scenario)
        if now.supports == 0 or now.stuck or now.robot > 0:
            continue
        p0, p1 = np.asarray(configs[i][1]), np.asarray(configs[i + 1][1])
        turn = _rot_angle(quat_to_matrix(p0[3:]), quat_to_matrix(p1[3:]))
        out.record(
            "unpushed_slide",
            max(float(np.linalg.norm(p1[:3] - p0[:3])), turn),
            TOL_POS,
            f"q_{i}->q_{i + 1}",
        )
