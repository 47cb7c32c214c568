"""Palm retargeting: arm joint references that keep each palm on the box as planned.

The floating base is not actuated, so joint-space tracking leaves the pelvis a few
centimetres off the plan (the soles' compliance, the legs' tracking error under load),
and the hands, at the end of the chain, inherit it: one centimetre is the gap between a
grasp and a box pushed away. A humanoid controller closes that loop in task space. Here
each arm's seven joints (shoulder to wrist; waist and legs keep the plan's joint
references) are corrected, every ``PERIOD`` steps, so that with the robot's *measured*
base, leg and waist state the palm's pose relative to the *measured* box is the plan's:

    T_des = T_box,sim · T_box,plan⁻¹ · T_palm,plan

by one damped Gauss-Newton step on the palm's SE(3) error (log map, local frame) from the
previous correction, ``Δq = (JᵀJ + λ²I)⁻¹ Jᵀ e`` with the palm Jacobian's arm columns,
each joint's correction bounded by ``MAX_CORRECTION``.

While the plan holds the box between both palms, each palm also pushes an extra
``SQUEEZE_N`` along its normal into the box (``τ += Jᵀ f``): an internal force of the
grasp, which cancels on the box and changes none of the plan's net wrenches, but gives the
friction cones the margin a real grasp keeps against the engine's contact compliance.

A palm is retargeted while the plan has it on the box and in the stages before its first
touch (the reach); once the plan lets go the correction fades out linearly over
``FADE_S``, so a released (or thrown) box is not chased.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from locoman.common.modes import Mode
from locoman.common.robot import RobotModel
from locoman.common.trajectory import Trajectory

#: Extra normal force of each palm of a two-handed grasp [N].
SQUEEZE_N = 20.0
#: Control steps between two corrections.
PERIOD = 2
#: Damping λ of the least-squares step [rad⁻¹ scale, unitless].
DAMPING = 0.05
#: Largest correction of one joint [rad].
MAX_CORRECTION = 0.35
#: Time over which a correction fades out after the plan releases the palm [s].
FADE_S = 0.1


def _pose(p7) -> pin.SE3:
    x, y, z, w = p7[3:7]
    return pin.SE3(pin.Quaternion(w, x, y, z).normalized().toRotationMatrix(), np.asarray(p7[:3]))


class PalmRetarget:
    """The arm corrections of the module docstring for one plan."""

    def __init__(self, robot: RobotModel, traj: Trajectory):
        self.model = robot.model
        self.data = self.model.createData()
        sc = traj.scenario_obj()
        modes = [Mode.parse(text, sc) for text in traj.modes]
        self.palms = []  # (frame id, arm v-columns, active per stage)
        names = [
            n
            for n in traj.interfaces
            if sc.interface(n).body == "robot" and "palm" in sc.interface(n).frame
        ]
        for name in names:
            iface = sc.interface(name)
            fid = self.model.getFrameId(iface.frame)
            joint = self.model.frames[fid].parentJoint
            cols = [
                self.model.joints[j].idx_v
                for j in self.model.supports[joint]
                if any(k in self.model.names[j] for k in ("shoulder", "elbow", "wrist"))
            ]
            on_box = [
                not m[name].free and sc.interface(m[name].partner).body == "object" for m in modes
            ]
            first = on_box.index(True) if any(on_box) else len(modes)
            active = [on or k < first for k, on in enumerate(on_box)]
            self.palms.append((fid, np.array(cols), active))
        self.both = [
            sum(not m[n].free and sc.interface(m[n].partner).body == "object" for n in names) == 2
            for m in modes
        ]
        self.traj = traj
        self.delta = np.zeros(self.model.nv)
        self.weight = np.zeros(len(self.palms))
        self._stage = np.asarray(traj.mode_index)

    def _stage_at(self, t: float) -> int | None:
        i = int(np.searchsorted(self.traj.t, t, side="right") - 1)
        return None if i >= self.traj.n_intervals else int(self._stage[i])

    def _box_plan(self, t: float) -> pin.SE3:
        traj = self.traj
        i = int(np.clip(np.searchsorted(traj.t, t, side="right") - 1, 0, traj.n_intervals - 1))
        tw = np.asarray(traj.object_twist[i + 1])
        return _pose(traj.object_pose[i]) * pin.exp6(pin.Motion((t - traj.t[i]) * tw))

    def _applied(self) -> np.ndarray:
        out = np.zeros(self.model.nv)
        for p, (_, cols, _) in enumerate(self.palms):
            out[cols] = self.weight[p] * self.delta[cols]
        return out

    def correct(self, t: float, dt: float, q_sim, box_sim, q_ref) -> tuple[np.ndarray, np.ndarray]:
        """(the corrected joint reference (nq,), the squeeze torque (nv,) [N·m]) at time
        ``t`` [s], ``dt`` [s] after the last call, given the measured robot configuration
        ``q_sim`` and box pose ``box_sim`` (x y z + quaternion x y z w), both in
        pinocchio's conventions."""
        model, data = self.model, self.data
        stage = self._stage_at(t)
        box_rel = _pose(box_sim) * self._box_plan(t).inverse()
        pin.framesForwardKinematics(model, data, q_ref)
        targets = [box_rel * data.oMf[fid] for fid, _, _ in self.palms]
        q = np.array(q_sim)
        q_arm = pin.integrate(model, q_ref, self.delta)
        for _, cols, _ in self.palms:
            q[cols + 1] = q_arm[cols + 1]  # arm joints are 1-dof: q index = v index + 1
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        for p, (fid, cols, active) in enumerate(self.palms):
            if stage is None or not active[stage]:
                self.weight[p] = max(0.0, self.weight[p] - dt / FADE_S)
                continue
            self.weight[p] = 1.0
            err = pin.log6(data.oMf[fid].inverse() * targets[p]).vector
            J = pin.getFrameJacobian(model, data, fid, pin.LOCAL)[:, cols]
            step = np.linalg.solve(J.T @ J + DAMPING**2 * np.eye(len(cols)), J.T @ err)
            self.delta[cols] = np.clip(self.delta[cols] + step, -MAX_CORRECTION, MAX_CORRECTION)
        squeeze = np.zeros(model.nv)
        if stage is not None and self.both[stage]:
            pin.computeJointJacobians(model, data, q_sim)
            pin.updateFramePlacements(model, data)
            for fid, _, _ in self.palms:
                J = pin.getFrameJacobian(model, data, fid, pin.LOCAL)
                squeeze += J[2] * SQUEEZE_N  # frame z: the palm's normal, into the box
        return pin.integrate(model, q_ref, self._applied()), squeeze
