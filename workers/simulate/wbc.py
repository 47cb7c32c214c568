"""Whole-body QP: joint torques that track the plan with balance, inside the contact cones.

Every ``PERIOD`` engine steps, at the measured state (q, v), one QP (proxsuite, dense)
over the generalised acceleration a and the 6-D wrench f_s of each sole (world axes,
about the sole frame's origin):

    min  Σ_d W_d (a_d − a*_d)² + ε ‖f − f_plan‖²
    s.t. M_b a + h_b = J_bᵀ f + J_p,bᵀ w_p                 (the unactuated base, eq. 10's rnea rows)
         J_s a + J̇_s v = −K_c J_s v                        (a planned stance sole does not move)
         f_s = 0                                             (a sole the plan lifts)
         f_s in the sole's contact wrench cone (μ, CoP in the patch, torsion), shrunk by CONE_MARGIN
         |M_j a + h_j − J_jᵀ f − J_p,jᵀ w_p| ≤ TORQUE_MARGIN · effort   (each joint j)

with a* = a_plan + K_p (q_ref ⊖ q) + K_d (v_ref − v) for every degree of freedom, the
base included: the floating base is steered through the soles' wrenches, which is the
balance a joint-space controller lacks. a_plan is the plan's (v_{i+1} − v_i)/dt_i on
interval i, q_ref the plan's semi-implicit path (``controller.reference``, the arms
retargeted to the box by ``retarget``), w_p the plan's palm wrenches (plus the grasp
squeeze), f_plan the plan's sole wrenches. The torque is the joint rows of the dynamics
at the solution; it is held until the next QP.

Gains (module constants): base and joints K_p = 400 s⁻², K_d = 40 s⁻¹ (critically
damped, 20 rad/s), the base with weight 100 and each joint with weight 1 (measured on
the scenario-2 throw: base weight 10 with 100 s⁻² let the pelvis drift 1.7 m, 100 with
400 s⁻² keeps it within 6 cm); sole
velocity damping K_c = 20 s⁻¹; ε = 1e-4 N⁻². When the QP fails, the previous torque is
kept (proxsuite stops after ``MAX_ITER`` iterations).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import proxsuite

from locoman.common.contact_rules import torsion_limit
from locoman.common.modes import Mode
from locoman.common.robot import RobotModel
from locoman.common.trajectory import Trajectory

PERIOD = 2
BASE_KP, BASE_KD, BASE_W = 400.0, 40.0, 100.0
JOINT_KP, JOINT_KD, JOINT_W = 400.0, 40.0, 1.0
CONTACT_KD = 20.0
WRENCH_REG = 1e-4
TORQUE_MARGIN = 0.95
CONE_MARGIN = 0.9
CONE_ROWS = 11
#: proxsuite iterations per QP (a feasible one takes 5–30).
MAX_ITER = 200


def _cone(mu: float, hx: float, hy: float, tors: float) -> np.ndarray:
    """(11, 6) rows c with c · w_local ≤ 0 for a sole wrench in the sole frame (z out of
    the sole: the normal force is −w_z)."""
    rows = [[0, 0, 1, 0, 0, 0]]
    for axis, bound in ((0, mu), (1, mu), (3, hy), (4, hx), (5, tors)):
        for sign in (1.0, -1.0):
            r = np.zeros(6)
            r[axis], r[2] = sign, bound
            rows.append(r)
    return np.array(rows, dtype=float)


class WholeBodyQP:
    """The controller of the module docstring for one plan."""

    def __init__(self, robot: RobotModel, traj: Trajectory, effort: np.ndarray):
        self.model = model = robot.model
        self.data = model.createData()
        self.traj = traj
        sc = traj.scenario_obj()
        self.modes = [Mode.parse(text, sc) for text in traj.modes]
        self.nv = model.nv
        self.effort = TORQUE_MARGIN * np.asarray(effort, dtype=float)
        self.soles, self.palms = [], []
        for k, name in enumerate(traj.interfaces):
            iface = sc.interface(name)
            if iface.body != "robot":
                continue
            fid = model.getFrameId(iface.frame)
            if "sole" in iface.frame:
                hx, hy = robot.contact_patches[iface.frame]
                self.soles.append((name, k, fid, hx, hy))
            else:
                self.palms.append((name, k, fid))
        self.cones = {}
        for name, _, _, hx, hy in self.soles:
            for m in self.modes:
                st = m[name]
                if st.free or st.partner in self.cones:
                    continue
                mu = CONE_MARGIN * sc.interface(st.partner).friction / np.sqrt(2.0)
                tors = CONE_MARGIN * torsion_limit((hx, hy), sc.interface(st.partner).friction, 1.0)
                self.cones[st.partner] = _cone(mu, CONE_MARGIN * hx, CONE_MARGIN * hy, tors)
        self.kp = np.r_[[BASE_KP] * 6, [JOINT_KP] * (self.nv - 6)]
        self.kd = np.r_[[BASE_KD] * 6, [JOINT_KD] * (self.nv - 6)]
        self.w = np.r_[[BASE_W] * 6, [JOINT_W] * (self.nv - 6)]
        self.acc = np.zeros((traj.n_intervals, self.nv))
        for i, dt in enumerate(traj.dt):
            self.acc[i] = (traj.v[i + 1] - traj.v[i]) / dt
        self.palm_w, self.sole_w = self._plan_wrenches()
        nf = 6 * len(self.soles)
        self.n = self.nv + nf
        self.qp = proxsuite.proxqp.dense.QP(
            self.n, 6 + nf, CONE_ROWS * len(self.soles) + self.nv - 6
        )
        self.qp.settings.eps_abs = 1e-6
        self.qp.settings.verbose = False
        self.qp.settings.max_iter = MAX_ITER  # an infeasible QP (a fallen robot) stops here
        self.tau = None
        self.failures = 0

    def _plan_wrenches(self):
        """Per interval (+ the hold), the plan's palm and sole wrenches moved to each
        frame's origin (world axes), using the plan's own configuration."""
        model, data, traj = self.model, self.data, self.traj
        n = traj.n_intervals
        palm = np.zeros((n + 1, len(self.palms), 6))
        sole = np.zeros((n + 1, len(self.soles), 6))
        hold = len(traj.hold_wrenches) > 0
        for i in range(n + 1):
            q = traj.q[min(i, n)]
            if i < n:
                w, pts = traj.wrenches[i], traj.contact_points[i]
            elif hold:
                w, pts = traj.hold_wrenches, traj.hold_points
            else:
                continue
            pin.framesForwardKinematics(model, data, q)
            for group, out in ((self.palms, palm), (self.soles, sole)):
                for j, item in enumerate(group):
                    k, fid = item[1], item[2]
                    f, m = np.asarray(w[k, :3]), np.asarray(w[k, 3:])
                    r = np.asarray(pts[k]) - data.oMf[fid].translation
                    out[i, j] = np.r_[f, m + np.cross(r, f)]
        return palm, sole

    def _stage(self, t: float) -> tuple[int, int]:
        """(interval, mode index) at ``t``; the settle is interval N with mode c_K."""
        traj = self.traj
        i = int(np.searchsorted(traj.t, t, side="right") - 1)
        if i >= traj.n_intervals:
            return traj.n_intervals, len(self.modes) - 1
        return i, int(traj.mode_index[i])

    def torque(self, t: float, q, v, q_ref, v_ref, squeeze) -> np.ndarray:
        """Joint torques (nv − 6,) [N·m] at time ``t`` [s] for the measured (q, v)."""
        model, data, nv = self.model, self.data, self.nv
        i, k = self._stage(t)
        mode = self.modes[k]
        a_plan = self.acc[i] if i < self.traj.n_intervals else np.zeros(nv)
        a_des = a_plan + self.kp * pin.difference(model, q, q_ref) + self.kd * (v_ref - v)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        h = pin.nonLinearEffects(model, data, q, v)
        pin.forwardKinematics(model, data, q, v, np.zeros(nv))
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        ext = -squeeze.copy()  # J_pᵀ w_p: the palms' load on the robot
        for j, (_, _, fid) in enumerate(self.palms):
            J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            ext += J.T @ self.palm_w[i, j]
        nf = 6 * len(self.soles)
        H = np.zeros((self.n, self.n))
        g = np.zeros(self.n)
        H[:nv, :nv] = np.diag(self.w)
        g[:nv] = -self.w * a_des
        A = np.zeros((6 + nf, self.n))
        b = np.zeros(6 + nf)
        C = np.zeros((CONE_ROWS * len(self.soles) + nv - 6, self.n))
        lo = np.full(C.shape[0], -np.inf)
        up = np.zeros(C.shape[0])
        A[:6, :nv] = M[:6]
        b[:6] = -h[:6] + ext[:6]
        Jt = np.zeros((nv, nf))
        for j, (name, _, fid, _, _) in enumerate(self.soles):
            c = slice(nv + 6 * j, nv + 6 * j + 6)
            J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            Jt[:, 6 * j : 6 * j + 6] = J.T
            H[c, c] = WRENCH_REG * np.eye(6)
            g[c] = -WRENCH_REG * self.sole_w[i, j]
            rows = slice(6 + 6 * j, 12 + 6 * j)
            st = mode[name]
            cone_rows = slice(CONE_ROWS * j, CONE_ROWS * (j + 1))
            if st.free:
                A[rows, c] = np.eye(6)
                continue
            dJv = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            A[rows, :nv] = J
            b[rows] = -dJv.vector - CONTACT_KD * (J @ v)
            R = data.oMf[fid].rotation
            rot = np.zeros((6, 6))
            rot[:3, :3] = rot[3:, 3:] = R.T
            C[cone_rows, c] = self.cones[st.partner] @ rot
        A[:6, nv:] = -Jt[:6]
        tr = slice(CONE_ROWS * len(self.soles), C.shape[0])
        C[tr, :nv] = M[6:]
        C[tr, nv:] = -Jt[6:]
        lo[tr] = -self.effort - h[6:] + ext[6:]
        up[tr] = self.effort - h[6:] + ext[6:]
        self.qp.init(H, g, A, b, C, lo, up)
        self.qp.solve()
        x = self.qp.results.x
        if (
            self.qp.results.info.status != proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
            or not np.all(np.isfinite(x))
        ):
            self.failures += 1
            if self.tau is not None:
                return self.tau
            x = np.zeros(self.n)
        a, f = x[:nv], x[nv:]
        self.tau = (M @ a + h - Jt @ f - ext)[6:]
        return self.tau
