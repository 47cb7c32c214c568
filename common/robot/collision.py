"""Collision primitives of the G1, the box object, the table and the floor, with
differentiable CasADi signed distances and a coal reference implementation.

The robot is a set of spheres on its links (capsules as short sphere chains, so
every robot distance is an exact sphere distance). Environment and object are
boxes and the floor is the half-space ``z ≥ 0``. The object box collides with the
table and the floor through sample points (8 corners + 12 edge midpoints): the
minimum over corners is exact against the floor plane, and an upper bound of the
true box–box distance against the table.

Signed distance ``d`` [m]: > 0 apart, < 0 penetrating (minus penetration depth).
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np

from locoman.common.errors import ModelError
from locoman.common.robot import lie
from locoman.common.robot.primitives import (  # noqa: F401  (re-exported)
    N_OBJECT_SAMPLES,
    PAIR_KINDS,
    SPHERES,
    Pair,
    Sphere,
    box_samples,
    coal_box_distance,
    coal_distances,
    collision_pairs,
    robot_spheres,
)

#: ε [m] of the smooth norm ``sqrt(|x|² + ε²) − ε`` (value error ≤ ε, Hessian ≤ 1/ε).
SMOOTH_EPS = 1e-7


# ----------------------------------------------------------------------------- SDFs
def smooth_norm(x, eps: float = SMOOTH_EPS):
    """``sqrt(|x|² + ε²) − ε`` [m]: |x| to within ε, smooth (finite Hessian) at 0."""
    return ca.sqrt(ca.dot(x, x) + eps * eps) - eps


def sd_point_box(p, center, R, half):
    """Signed distance [m] of world point ``p`` to a box (centre, rotation R, half sizes)."""
    loc = R.T @ (p - center)
    qv = ca.fabs(loc) - half
    outside = smooth_norm(ca.fmax(qv, 0))
    inside = ca.fmin(ca.fmax(qv[0], ca.fmax(qv[1], qv[2])), 0)
    return outside + inside


def sd_sphere_box(p, r, center, R, half):
    """Signed distance [m] of a sphere (centre p, radius r) to a box."""
    return sd_point_box(p, center, R, half) - r


def sd_sphere_sphere(pa, ra, pb, rb):
    """Signed distance [m] between two spheres."""
    return smooth_norm(pa - pb) - ra - rb


def sd_sphere_floor(p, r, height: float = 0.0):
    """Signed distance [m] of a sphere to the floor half-space ``z ≤ height``."""
    return p[2] - height - r


class CollisionModel:
    """Builds one CasADi function for all requested collision distances.

    Args:
        symbolic: a ``SymbolicModel`` of the robot model the spheres live on.
        spheres: robot spheres (default ``SPHERES`` present in the model).
    """

    def __init__(self, symbolic, spheres: Sequence[Sphere] | None = None):
        self.symbolic = symbolic
        self.spheres = tuple(spheres) if spheres is not None else robot_spheres(symbolic.model)
        self._by_name = {s.name: s for s in self.spheres}
        self._centers: dict[str, ca.SX] = {}

    def sphere_center(self, name: str):
        """World centre [m] of sphere ``name`` as SX in ``symbolic.q``."""
        if name not in self._centers:
            s = self._by_name[name]
            p, R = self.symbolic.placement_expr(s.frame)
            self._centers[name] = p + R @ ca.DM(s.center)
        return self._centers[name]

    def distance_function(self, pairs: Sequence[Pair] | None = None, name: str = "collision"):
        """``(q, obj_pose, obj_half, table_center, table_half) → d [len(pairs)]`` [m].

        Inputs: ``q`` [nq]; ``obj_pose`` [7] object centre position [m] and
        quaternion (x y z w, body → world); ``obj_half`` [3] half sizes [m];
        ``table_center`` [3], ``table_half`` [3]: the axis-aligned table box [m].
        The floor is ``z = 0``.
        """
        pairs = tuple(pairs) if pairs is not None else collision_pairs(spheres=self.spheres)
        q = self.symbolic.q
        pose = ca.SX.sym("obj_pose", 7)
        oh = ca.SX.sym("obj_half", 3)
        tc = ca.SX.sym("table_center", 3)
        th = ca.SX.sym("table_half", 3)
        Ro = lie.quat_to_rot(pose[3:7])
        samples = box_samples(np.ones(3))
        eye = ca.DM.eye(3)
        d = []
        for pr in pairs:
            if pr.a.startswith("object:"):
                pt = pose[0:3] + Ro @ (ca.DM(samples[int(pr.a[7:])]) * oh)
                d.append(sd_point_box(pt, tc, eye, th) if pr.b == "table" else pt[2])
                continue
            if pr.a not in self._by_name:
                raise ModelError(f"pair {pr} names an unknown sphere {pr.a!r}")
            sa, pa = self._by_name[pr.a], self.sphere_center(pr.a)
            if pr.b == "object":
                d.append(sd_sphere_box(pa, sa.radius, pose[0:3], Ro, oh))
            elif pr.b == "table":
                d.append(sd_sphere_box(pa, sa.radius, tc, eye, th))
            elif pr.b == "floor":
                d.append(sd_sphere_floor(pa, sa.radius))
            else:
                sb = self._by_name[pr.b]
                d.append(sd_sphere_sphere(pa, sa.radius, self.sphere_center(pr.b), sb.radius))
        return ca.Function(
            name,
            [q, pose, oh, tc, th],
            [ca.vertcat(*d)],
            ["q", "obj_pose", "obj_half", "table_center", "table_half"],
            ["d"],
            {"cse": True},
        )
