"""CasADi symbolic model of a pinocchio ``Model``: FK, velocities, CoM, centroidal
momentum, RNEA and configuration-space integrate / difference.

The PyPI ``pin`` wheel has no ``pinocchio.casadi``, so this module walks the
pinocchio model (joint placements, joint types, link inertias) and rebuilds the
algorithms in CasADi SX. Pinocchio stays the reference: ``tests/common`` checks
every function against it to ≤ 1e-9.

Conventions (pinocchio's):

* configuration ``q`` [nq]: free-flyer ``(x, y, z, qx, qy, qz, qw)`` then one angle
  [rad] per revolute joint; velocity ``v`` [nv]: free-flyer ``(v, ω)`` **in the base
  (local) frame** then joint rates [rad/s].
* the free-flyer quaternion is *not* normalised: FK uses Eigen's
  ``toRotationMatrix`` formula on ``q`` as given (bit-for-bit pinocchio's
  behaviour), so a non-unit quaternion yields a scaled, non-orthogonal "rotation".
  NLPs must add ``|quat|² = 1`` or move in the tangent space with ``integrate()``.
* spatial vectors are ``(linear, angular)``; gravity is ``model.gravity``.

Every ``casadi.Function`` is built on SX once per instance (cached) and can be
called with SX, MX or numeric arguments.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import pinocchio as pin

from locoman.common.errors import ModelError
from locoman.common.robot import lie

_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


@dataclass(frozen=True)
class _Joint:
    kind: str  # "freeflyer" | "revolute"
    axis: tuple[float, float, float] | None
    idx_q: int
    idx_v: int
    parent: int
    R0: np.ndarray  # joint placement in parent joint frame
    p0: np.ndarray


def _parse_joint(model: pin.Model, j: int) -> _Joint:
    jm = model.joints[j]
    name = jm.shortname()
    M = model.jointPlacements[j]
    common = dict(
        idx_q=jm.idx_q,
        idx_v=jm.idx_v,
        parent=model.parents[j],
        R0=np.array(M.rotation),
        p0=np.array(M.translation),
    )
    if name == "JointModelFreeFlyer":
        return _Joint(kind="freeflyer", axis=None, **common)
    if name in ("JointModelRX", "JointModelRY", "JointModelRZ"):
        return _Joint(kind="revolute", axis=_AXES[name[-1]], **common)
    if name == "JointModelRevoluteUnaligned":
        axis = np.asarray(jm.extract().axis, dtype=float)
        return _Joint(kind="revolute", axis=tuple(axis / np.linalg.norm(axis)), **common)
    raise ModelError(
        f"joint {model.names[j]!r} has type {name}; the symbolic model supports "
        "JointModelFreeFlyer, JointModelRX/RY/RZ and JointModelRevoluteUnaligned"
    )


def _axis_rotation(axis, q):
    """Rotation matrix of angle ``q`` [rad] about a unit ``axis`` (Rodrigues)."""
    c, s = ca.cos(q), ca.sin(q)
    if axis == _AXES["X"]:
        return ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, c, -s), ca.horzcat(0, s, c))
    if axis == _AXES["Y"]:
        return ca.vertcat(ca.horzcat(c, 0, s), ca.horzcat(0, 1, 0), ca.horzcat(-s, 0, c))
    if axis == _AXES["Z"]:
        return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))
    u = ca.DM(axis)
    K = lie.skew(u)
    return ca.DM.eye(3) + s * K + (1 - c) * (K @ K)


class SymbolicModel:
    """CasADi functions of a pinocchio model (free-flyer + revolute joints).

    Args:
        model: a ``pinocchio.Model`` whose joints are a free-flyer and/or revolute
            joints (RX/RY/RZ/RevoluteUnaligned). Raises ``ModelError`` otherwise.

    Attributes:
        q, v, a: the SX symbols the cached expressions are written in.
    """

    def __init__(self, model: pin.Model):
        self.model = model
        self.nq, self.nv = model.nq, model.nv
        self.joints = [None] + [_parse_joint(model, j) for j in range(1, model.njoints)]
        self.q = ca.SX.sym("q", self.nq)
        self.v = ca.SX.sym("v", self.nv)
        self.a = ca.SX.sym("a", self.nv)
        self._fn: dict[tuple, ca.Function] = {}
        self._kin: list | None = None
        self._vel: list | None = None

    # ------------------------------------------------------------------ expressions
    def _joint_motion(self, j: int, q):
        """(R, p) of ``liMi = jointPlacement · jointMotion(q)``, and motion subspace."""
        jt = self.joints[j]
        if jt.kind == "freeflyer":
            Rj = lie.quat_to_rot(q[jt.idx_q + 3 : jt.idx_q + 7])
            pj = q[jt.idx_q : jt.idx_q + 3]
            return ca.DM(jt.R0) @ Rj, ca.DM(jt.p0) + ca.DM(jt.R0) @ pj
        Rj = _axis_rotation(jt.axis, q[jt.idx_q])
        return ca.DM(jt.R0) @ Rj, ca.DM(jt.p0)

    def _local(self, j: int, qdot):
        """Joint velocity ``S q̇`` in the child frame, as (linear, angular)."""
        jt = self.joints[j]
        if jt.kind == "freeflyer":
            return qdot[jt.idx_v : jt.idx_v + 3], qdot[jt.idx_v + 3 : jt.idx_v + 6]
        return ca.DM.zeros(3), ca.DM(jt.axis) * qdot[jt.idx_v]

    def kinematics(self):
        """Per joint: ``liMi`` (R, p) and world placement ``oMi`` (R, p), in ``self.q``."""
        if self._kin is None:
            li, om = [None], [(ca.DM.eye(3), ca.DM.zeros(3))]
            for j in range(1, self.model.njoints):
                R, p = self._joint_motion(j, self.q)
                Rp, pp = om[self.joints[j].parent]
                li.append((R, p))
                om.append((Rp @ R, pp + Rp @ p))
            self._kin = (li, om)
        return self._kin

    def _velocities(self):
        """Local spatial velocity (v_i, ω_i) of every joint frame, in (q, v)."""
        if self._vel is None:
            li, _ = self.kinematics()
            vel = [(ca.DM.zeros(3), ca.DM.zeros(3))]
            for j in range(1, self.model.njoints):
                R, p = li[j]
                vp, wp = vel[self.joints[j].parent]
                sl, sa = self._local(j, self.v)
                w = R.T @ wp + sa
                v = R.T @ (vp + ca.cross(wp, p)) + sl
                vel.append((v, w))
            self._vel = vel
        return self._vel

    def frame_id(self, frame_name: str) -> int:
        """Index of a frame; ``ModelError`` naming a few valid frames if unknown."""
        if not self.model.existFrame(frame_name):
            names = [f.name for f in self.model.frames]
            raise ModelError(
                f"unknown frame {frame_name!r}; e.g. {names[:8]} ({len(names)} frames)"
            )
        return self.model.getFrameId(frame_name)

    def placement_expr(self, frame_name: str):
        """World placement ``oMf`` of a frame as SX ``(p [3], R [3×3])`` in ``self.q``."""
        f = self.model.frames[self.frame_id(frame_name)]
        _, om = self.kinematics()
        Ri, pi = om[f.parentJoint]
        return pi + Ri @ ca.DM(f.placement.translation), Ri @ ca.DM(f.placement.rotation)

    # ------------------------------------------------------------------ functions
    def _cached(self, key, build):
        if key not in self._fn:
            self._fn[key] = build()
        return self._fn[key]

    def frame_placement(self, frame_name: str) -> ca.Function:
        """``q → (p [m] (3), R (3×3))``: world placement ``oMf`` of ``frame_name``."""

        def build():
            p, R = self.placement_expr(frame_name)
            return ca.Function(
                f"fk_{frame_name}", [self.q], [p, R], ["q"], ["p", "R"], {"cse": True}
            )

        return self._cached(("fk", frame_name), build)

    def frame_velocity(self, frame_name: str) -> ca.Function:
        """``(q, v) → ν [6]``: frame spatial velocity (linear [m/s], angular [rad/s]),
        ``LOCAL_WORLD_ALIGNED`` (world axes, at the frame origin)."""

        def build():
            f = self.model.frames[self.frame_id(frame_name)]
            _, om = self.kinematics()
            Ri, _ = om[f.parentJoint]
            vi, wi = self._velocities()[f.parentJoint]
            lin = Ri @ (vi + ca.cross(wi, ca.DM(f.placement.translation)))
            ang = Ri @ wi
            return ca.Function(
                f"vel_{frame_name}",
                [self.q, self.v],
                [ca.vertcat(lin, ang)],
                ["q", "v"],
                ["nu"],
                {"cse": True},
            )

        return self._cached(("vel", frame_name), build)

    def _com_expr(self):
        _, om = self.kinematics()
        mass = sum(self.model.inertias[j].mass for j in range(1, self.model.njoints))
        c = ca.DM.zeros(3)
        for j in range(1, self.model.njoints):
            Y = self.model.inertias[j]
            R, p = om[j]
            c = c + Y.mass * (p + R @ ca.DM(Y.lever))
        return c / mass

    def com(self) -> ca.Function:
        """``q → c [m] (3)``: centre of mass in the world frame."""
        return self._cached(
            ("com",),
            lambda: ca.Function("com", [self.q], [self._com_expr()], ["q"], ["c"], {"cse": True}),
        )

    def centroidal_momentum(self) -> ca.Function:
        """``(q, v) → h [6]``: linear momentum [kg·m/s] and angular momentum about the
        CoM [kg·m²/s], world axes (``pin.computeCentroidalMomentum``; h = A_G(q) v)."""

        def build():
            _, om = self.kinematics()
            vel = self._velocities()
            c = self._com_expr()
            L, K = ca.DM.zeros(3), ca.DM.zeros(3)
            for j in range(1, self.model.njoints):
                Y = self.model.inertias[j]
                R, p = om[j]
                v, w = vel[j]
                lever = ca.DM(Y.lever)
                l_loc = Y.mass * (v + ca.cross(w, lever))
                k_loc = ca.DM(Y.inertia) @ w  # about the body CoM
                l_w = R @ l_loc
                L = L + l_w
                K = K + R @ k_loc + ca.cross(p + R @ lever - c, l_w)
            return ca.Function(
                "centroidal_momentum",
                [self.q, self.v],
                [ca.vertcat(L, K)],
                ["q", "v"],
                ["h"],
                {"cse": True},
            )

        return self._cached(("hg",), build)

    def rnea(self) -> ca.Function:
        """``(q, v, a) → τ [nv]``: inverse dynamics ``M(q) a + C(q, v) v + g(q)``
        (Featherstone's RNEA, pinocchio's ``rnea``); base rows are the base wrench
        [N, N·m] in the base frame, joint rows torques [N·m]."""

        def build():
            li, _ = self.kinematics()
            vel = self._velocities()
            n = self.model.njoints
            g = np.array(self.model.gravity.linear)
            acc = [(ca.DM(-g), ca.DM.zeros(3))]
            forces = [None]
            for j in range(1, n):
                R, p = li[j]
                ap, alp = acc[self.joints[j].parent]
                v, w = vel[j]
                sl, sa = self._local(j, self.v)
                al, aa = self._local(j, self.a)
                # a_i = iXλ a_λ + S q̈ + v_i × S q̇
                lin = R.T @ (ap + ca.cross(alp, p)) + al + ca.cross(w, sl) + ca.cross(v, sa)
                ang = R.T @ alp + aa + ca.cross(w, sa)
                acc.append((lin, ang))
                Y = self.model.inertias[j]
                m, cl, Ic = Y.mass, ca.DM(Y.lever), ca.DM(Y.inertia)

                def inertia_apply(vl, va, m=m, cl=cl, Ic=Ic):
                    f = m * (vl + ca.cross(va, cl))
                    return f, Ic @ va + ca.cross(cl, f)

                fa, na = inertia_apply(lin, ang)
                hv, hw = inertia_apply(v, w)
                forces.append([fa + ca.cross(w, hv), na + ca.cross(w, hw) + ca.cross(v, hv)])
            tau = [None] * self.nv
            for j in range(n - 1, 0, -1):
                jt = self.joints[j]
                f, nm = forces[j]
                if jt.kind == "freeflyer":
                    for k in range(3):
                        tau[jt.idx_v + k] = f[k]
                        tau[jt.idx_v + 3 + k] = nm[k]
                else:
                    tau[jt.idx_v] = ca.dot(ca.DM(jt.axis), nm)
                if jt.parent > 0:
                    R, p = li[j]
                    fp = R @ f
                    forces[jt.parent][0] = forces[jt.parent][0] + fp
                    forces[jt.parent][1] = forces[jt.parent][1] + R @ nm + ca.cross(p, fp)
            return ca.Function(
                "rnea",
                [self.q, self.v, self.a],
                [ca.vertcat(*tau)],
                ["q", "v", "a"],
                ["tau"],
                {"cse": True},
            )

        return self._cached(("rnea",), build)

    def integrate(self) -> ca.Function:
        """``(q, dv) → q' = q ⊕ dv`` (``pin.integrate``): free-flyer by right
        multiplication with ``exp6(dv_base)`` (body frame), revolute joints additive."""

        def build():
            dv = ca.SX.sym("dv", self.nv)
            out = [None] * self.nq
            for jt in self.joints[1:]:
                iq, iv = jt.idx_q, jt.idx_v
                if jt.kind == "freeflyer":
                    p, quat = lie.pose_integrate(
                        self.q[iq : iq + 3], self.q[iq + 3 : iq + 7], dv[iv : iv + 6]
                    )
                    for k in range(3):
                        out[iq + k] = p[k]
                    for k in range(4):
                        out[iq + 3 + k] = quat[k]
                else:
                    out[iq] = self.q[iq] + dv[iv]
            return ca.Function(
                "integrate", [self.q, dv], [ca.vertcat(*out)], ["q", "dv"], ["q_next"]
            )

        return self._cached(("integrate",), build)

    def difference(self) -> ca.Function:
        """``(q0, q1) → dv`` with ``q0 ⊕ dv = q1`` (``pin.difference``): free-flyer
        ``log6(M0⁻¹ M1)`` (body frame; assumes unit quaternions), revolute ``q1 − q0``."""

        def build():
            q1 = ca.SX.sym("q1", self.nq)
            q0 = self.q
            out = [None] * self.nv
            for jt in self.joints[1:]:
                iq, iv = jt.idx_q, jt.idx_v
                if jt.kind == "freeflyer":
                    nu = lie.pose_difference(
                        q0[iq : iq + 3], q0[iq + 3 : iq + 7], q1[iq : iq + 3], q1[iq + 3 : iq + 7]
                    )
                    for k in range(6):
                        out[iv + k] = nu[k]
                else:
                    out[iv] = q1[iq] - q0[iq]
            return ca.Function("difference", [q0, q1], [ca.vertcat(*out)], ["q0", "q1"], ["dv"])

        return self._cached(("difference",), build)
