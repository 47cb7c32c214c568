"""Conversions between the trajectory file's state (pinocchio) and MuJoCo's qpos/qvel.

Pinocchio's free-flyer: position, quaternion ``x y z w``, velocity (v, ω) both in the
base frame. MuJoCo's free joint: position, quaternion ``w x y z``, linear velocity in the
world frame and angular velocity in the body frame. The box's twist in the file is in
its body frame (v, ω), so the same rule applies to it.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def _rot_xyzw(quat) -> np.ndarray:
    x, y, z, w = np.asarray(quat, dtype=float)
    return pin.Quaternion(w, x, y, z).normalized().toRotationMatrix()


def free_to_mujoco(pose, twist) -> tuple[np.ndarray, np.ndarray]:
    """(pose (7,) x y z w, body twist (6,)) → (qpos (7,) w x y z, qvel (6,) world v, body ω)."""
    pose, twist = np.asarray(pose, dtype=float), np.asarray(twist, dtype=float)
    R = _rot_xyzw(pose[3:7])
    qpos = np.concatenate([pose[:3], [pose[6]], pose[3:6]])
    qvel = np.concatenate([R @ twist[:3], twist[3:]])
    return qpos, qvel


def free_from_mujoco(qpos, qvel) -> tuple[np.ndarray, np.ndarray]:
    """The inverse of :func:`free_to_mujoco`."""
    qpos, qvel = np.asarray(qpos, dtype=float), np.asarray(qvel, dtype=float)
    quat = np.array([qpos[4], qpos[5], qpos[6], qpos[3]])
    quat /= np.linalg.norm(quat)
    R = _rot_xyzw(quat)
    return np.concatenate([qpos[:3], quat]), np.concatenate([R.T @ qvel[:3], qvel[3:]])


class StateMap:
    """Writes and reads the robot and the box in a MuJoCo ``MjData``.

    ``joint_qpos`` / ``joint_dof``: MuJoCo addresses of the pinocchio joints, in order;
    ``base_qpos``, ``base_dof``, ``box_qpos``, ``box_dof``: the free joints' addresses.
    """

    def __init__(self, model, joint_qpos, joint_dof):
        self.joint_qpos, self.joint_dof = np.asarray(joint_qpos), np.asarray(joint_dof)
        base = model.joint("root_joint").id
        box = model.body("box").jntadr[0]
        self.base_qpos, self.base_dof = model.jnt_qposadr[base], model.jnt_dofadr[base]
        self.box_qpos, self.box_dof = model.jnt_qposadr[box], model.jnt_dofadr[box]

    def write(self, data, q, v, box_pose, box_twist) -> None:
        """Set the robot to (q, v) (pinocchio) and the box to (pose, body twist)."""
        bq, bv = free_to_mujoco(np.r_[q[:7]], v[:6])
        data.qpos[self.base_qpos : self.base_qpos + 7] = bq
        data.qvel[self.base_dof : self.base_dof + 6] = bv
        data.qpos[self.joint_qpos] = q[7:]
        data.qvel[self.joint_dof] = v[6:]
        oq, ov = free_to_mujoco(box_pose, box_twist)
        data.qpos[self.box_qpos : self.box_qpos + 7] = oq
        data.qvel[self.box_dof : self.box_dof + 6] = ov

    def read(self, qpos, qvel) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(q, v, box pose, box body twist) from MuJoCo's qpos and qvel arrays."""
        b = self.base_qpos
        pose, twist = free_from_mujoco(qpos[b : b + 7], qvel[self.base_dof : self.base_dof + 6])
        q = np.concatenate([pose, qpos[self.joint_qpos]])
        v = np.concatenate([twist, qvel[self.joint_dof]])
        o = self.box_qpos
        box_pose, box_twist = free_from_mujoco(
            qpos[o : o + 7], qvel[self.box_dof : self.box_dof + 6]
        )
        return q, v, box_pose, box_twist
