"""The manipulated object: a rigid, homogeneous box.

Frames and units: the body frame sits at the box centre (= its CoM) with axes along
the box edges. A pose is ``(p [m], quat)`` with ``p`` the centre in the world frame
and ``quat = (x, y, z, w)`` rotating body → world (``R``). A twist ``ν = (v, ω)`` is
in the **body** frame: ``v = Rᵀ ṗ`` [m/s], ``ω`` [rad/s]; its "acceleration" is the
time derivative of those body components, ``(v̇, ω̇)`` [m/s², rad/s²]. Wrenches are
``(f [N], τ [N·m])`` in **world** axes, each applied at a world point [m] (the
trajectory-file convention).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from locoman.common.errors import ModelError
from locoman.common.robot import lie

GRAVITY = np.array([0.0, 0.0, -9.81])  # [m/s²], as pinocchio's default


@dataclass(frozen=True)
class RigidBox:
    """A box of full edge lengths ``size`` [m] and ``mass`` [kg].

    ``inertia`` [kg·m²] is the 3×3 rotational inertia about the centre in the body
    frame; default: homogeneous box, ``I_xx = m (b² + c²) / 12`` etc.
    """

    size: tuple[float, float, float]
    mass: float
    inertia: np.ndarray | None = None

    def __post_init__(self):
        size = np.asarray(self.size, dtype=float)
        if size.shape != (3,) or np.any(size <= 0) or not np.all(np.isfinite(size)):
            raise ModelError(f"box size must be three positive lengths [m], got {self.size!r}")
        if not (np.isfinite(self.mass) and self.mass > 0):
            raise ModelError(f"box mass must be positive [kg], got {self.mass!r}")
        object.__setattr__(self, "size", tuple(float(s) for s in size))
        if self.inertia is None:
            a, b, c = size
            inertia = self.mass / 12.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])
        else:
            inertia = np.asarray(self.inertia, dtype=float)
            if inertia.shape != (3, 3) or not np.allclose(inertia, inertia.T):
                raise ModelError("box inertia must be a symmetric 3×3 matrix [kg·m²]")
            if np.any(np.linalg.eigvalsh(inertia) <= 0):
                raise ModelError("box inertia must be positive definite")
        inertia.setflags(write=False)
        object.__setattr__(self, "inertia", inertia)

    @property
    def half(self) -> np.ndarray:
        """Half edge lengths [m]."""
        return 0.5 * np.asarray(self.size)

    def integrate(self) -> ca.Function:
        """``(pose [7], twist [6], dt [s]) → pose'``: ``M' = M · exp6(ν dt)`` (constant
        body twist over dt; the quaternion stays unit if it was)."""
        pose, nu, dt = ca.SX.sym("pose", 7), ca.SX.sym("twist", 6), ca.SX.sym("dt")
        p, quat = lie.pose_integrate(pose[0:3], pose[3:7], nu * dt)
        return ca.Function(
            "box_integrate",
            [pose, nu, dt],
            [ca.vertcat(p, quat)],
            ["pose", "twist", "dt"],
            ["pose_next"],
        )

    def difference(self) -> ca.Function:
        """``(pose0, pose1) → ν [6]`` body-frame ``log6(M0⁻¹ M1)`` ([m], [rad])."""
        a, b = ca.SX.sym("pose0", 7), ca.SX.sym("pose1", 7)
        nu = lie.pose_difference(a[0:3], a[3:7], b[0:3], b[3:7])
        return ca.Function("box_difference", [a, b], [nu], ["pose0", "pose1"], ["dnu"])

    def newton_euler(self, n_wrenches: int) -> ca.Function:
        """Newton–Euler residual of the box with ``n_wrenches`` applied wrenches.

        ``(pose [7], twist [6], acc [6], wrenches [6×n], points [3×n]) → r [6]``:

        * ``r_f = m (v̇ + ω × v) − Rᵀ (Σ fᵢ + m g)``  [N]
        * ``r_τ = I ω̇ + ω × I ω − Rᵀ Σ (τᵢ + (pᵢ − p) × fᵢ)``  [N·m]

        (body frame, about the centre). ``r = 0`` iff the motion obeys the wrenches.
        Column i of ``wrenches`` is ``(fᵢ, τᵢ)`` in world axes, applied at world point
        ``points[:, i]``.
        """
        if n_wrenches < 0:
            raise ModelError("n_wrenches must be ≥ 0")
        pose, nu, acc = ca.SX.sym("pose", 7), ca.SX.sym("twist", 6), ca.SX.sym("acc", 6)
        W, P = ca.SX.sym("wrenches", 6, n_wrenches), ca.SX.sym("points", 3, n_wrenches)
        R = lie.quat_to_rot(pose[3:7])
        v, w = nu[0:3], nu[3:6]
        F = ca.DM(self.mass * GRAVITY)
        T = ca.DM.zeros(3)
        for i in range(n_wrenches):
            F = F + W[0:3, i]
            T = T + W[3:6, i] + ca.cross(P[:, i] - pose[0:3], W[0:3, i])
        I = ca.DM(self.inertia)  # noqa: E741
        r_f = self.mass * (acc[0:3] + ca.cross(w, v)) - R.T @ F
        r_t = I @ acc[3:6] + ca.cross(w, I @ w) - R.T @ T
        return ca.Function(
            "box_newton_euler",
            [pose, nu, acc, W, P],
            [ca.vertcat(r_f, r_t)],
            ["pose", "twist", "acc", "wrenches", "points"],
            ["residual"],
        )
