"""Per-knot kinematics of a trajectory with pinocchio numerics (no CasADi).

``Scene`` holds the model, the scenario and, per knot, what several checks share:
contact-frame placements, CoM, A_G(q) v and, per interval, the point Jacobians at
the stored contact points. Interface frames follow ``common.geometry``: the z axis
is the outward surface normal.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from locoman.common.geometry import fixed_surface, object_surface
from locoman.common.modes import Mode
from locoman.common.robot import RobotModel
from locoman.common.scenario import Scenario
from locoman.common.trajectory import Trajectory

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
Frame = tuple[np.ndarray, np.ndarray]  # (origin [m], rotation) in the world


def skew(x) -> np.ndarray:
    """[x]× such that skew(x) @ y = x × y."""
    return np.array([[0.0, -x[2], x[1]], [x[2], 0.0, -x[0]], [-x[1], x[0], 0.0]])


def pose_matrix(pose) -> np.ndarray:
    """Rotation of a pose ``(p, quat x y z w)`` (pinocchio's formula, no normalisation)."""
    pose = np.asarray(pose, dtype=float)
    return pin.Quaternion(pose[6], pose[3], pose[4], pose[5]).toRotationMatrix()


@dataclass
class Scene:
    """A trajectory with its scenario, robot model, parsed modes and per-knot kinematics."""

    traj: Trajectory
    scenario: Scenario
    robot: RobotModel
    modes: tuple[Mode, ...]

    def __post_init__(self) -> None:
        model, traj = self.robot.model, self.traj
        data = model.createData()
        self.gravity = np.array(model.gravity.linear)
        self.frames: list[dict[str, Frame]] = []
        self.com: list[np.ndarray] = []
        self.hg: list[np.ndarray] = []
        self.jac: list[dict[str, np.ndarray]] = []
        robot_ifaces = [
            (n, self.scenario.interface(n).frame)
            for n in traj.interfaces
            if self.scenario.interface(n).body == "robot"
        ]
        self.robot_interfaces = tuple(n for n, _ in robot_ifaces)
        for i in range(traj.n_intervals + 1):
            q, v = traj.q[i], traj.v[i]
            hg = pin.computeCentroidalMomentum(model, data, q, v)
            self.hg.append(np.concatenate([hg.linear, hg.angular]))
            self.com.append(np.array(pin.centerOfMass(model, data, q, False)))
            pin.computeJointJacobians(model, data, q)
            pin.updateFramePlacements(model, data)
            frames, jac = {}, {}
            for name, frame in robot_ifaces:
                fid = model.getFrameId(frame)
                M = data.oMf[fid]
                frames[name] = (np.array(M.translation), np.array(M.rotation))
                if i < traj.n_intervals:
                    jac[name] = self.point_jacobian(
                        data, fid, traj.contact_points[i, self.col(name)]
                    )
            self.frames.append(frames)
            self.jac.append(jac)

    def col(self, name: str) -> int:
        return self.traj.interfaces.index(name)

    def point_jacobian(self, data, fid: int, point) -> np.ndarray:
        """6×nv Jacobian (LOCAL_WORLD_ALIGNED) of the link point ``point`` [m, world]."""
        model = self.robot.model
        joint = model.frames[fid].parentJoint
        J = np.array(pin.getJointJacobian(model, data, joint, LWA))
        origin = data.oMi[joint].translation
        J[0:3] -= skew(np.asarray(point) - origin) @ J[3:6]
        return J

    def interface_frame(self, name: str, i: int) -> Frame:
        """World frame of interface ``name`` (active or passive) at knot i."""
        iface = self.scenario.interface(name)
        if iface.body == "robot":
            return self.frames[i][name]
        if iface.body == "object":
            return object_surface(self.scenario, iface, self.traj.object_pose[i])
        return fixed_surface(self.scenario, iface)

    def mode_at_knot(self, i: int) -> tuple[Mode, Mode]:
        """(previous, current) mode at knot i: equal inside a stage, c_{k-1}, c_k at a
        transition, (c_{K-1}, c_K) at the last knot (``common.contact_rules.touching``)."""
        traj = self.traj
        cur = self.modes[traj.stage_of(i)]
        prev = self.modes[int(traj.mode_index[i - 1])] if i > 0 else cur
        return prev, cur

    def wrench(self, i: int, name: str) -> np.ndarray:
        return self.traj.wrenches[i, self.col(name)]

    def point(self, i: int, name: str) -> np.ndarray:
        return self.traj.contact_points[i, self.col(name)]
