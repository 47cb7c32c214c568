"""The simulated motion as a trajectory file of the plan's contract (docs/trajectory.md).

Samples every ``RECORD_DT`` of the rollout, over the plan and the settle: q, v and the
box's pose and body twist as the engine integrated them, h = A_G(q) v from pinocchio,
and per active interface the contact wrench MuJoCo's solver applied on the interface's
own body (robot link, or the box for ``box_bottom``), in world axes, with the moment
about the interface's site (sole or palm frame, the box bottom's face centre). Stages
keep the plan's times; the settle belongs to the last stage, whose duration grows by it,
and the modes are the plan's. So ``locoman validate``, ``plot`` and ``show`` read it; the
validator judges it as a plan (a rollout is not a semi-implicit Euler solution, so its
integration checks are not expected to pass).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from locoman.common.geometry import object_surface
from locoman.common.trajectory import Trajectory
from locoman.workers.simulate.model import SceneModel
from locoman.workers.simulate.state import StateMap


def _interface_geoms(sm: SceneModel, name: str) -> tuple[set[int], set[int] | None]:
    """(geoms of the interface's own body, geoms it must touch or None = any)."""
    iface = sm.scenario.interface(name)
    if iface.body == "robot":
        return {sm.geom(iface.frame)}, None
    return {sm.geom("box")}, {sm.geom("floor"), sm.geom("table")}


def contact_wrenches(sm: SceneModel, data, interfaces) -> np.ndarray:
    """(n_interfaces, 6) the wrench on each interface's own body, moment about its site."""
    import mujoco

    m = sm.model
    out = np.zeros((len(interfaces), 6))
    f6 = np.zeros(6)
    for k, name in enumerate(interfaces):
        own, partners = _interface_geoms(sm, name)
        point = _site_point(sm, data, name)
        for c in range(data.ncon):
            con = data.contact[c]
            g1, g2 = int(con.geom1), int(con.geom2)
            if g2 in own and (partners is None or g1 in partners):
                sign = 1.0  # MuJoCo's contact force acts on geom2, along the normal g1 → g2
            elif g1 in own and (partners is None or g2 in partners):
                sign = -1.0
            else:
                continue
            mujoco.mj_contactForce(m, data, c, f6)
            frame = np.asarray(con.frame).reshape(3, 3)
            force = sign * frame.T @ f6[:3]
            torque = sign * frame.T @ f6[3:]
            out[k, :3] += force
            out[k, 3:] += np.cross(np.asarray(con.pos) - point, force) + torque
    return out


def _site_point(sm: SceneModel, data, name: str) -> np.ndarray:
    iface = sm.scenario.interface(name)
    if iface.body == "robot":
        return np.array(data.site_xpos[sm.model.site(iface.frame).id])
    b = sm.body("box")
    pose = np.concatenate([data.xpos[b], _xyzw(data.xquat[b])])
    return object_surface(sm.scenario, iface, pose)[0]


def _xyzw(wxyz) -> np.ndarray:
    return np.array([wxyz[1], wxyz[2], wxyz[3], wxyz[0]])


def simulated_trajectory(sm: SceneModel, plan: Trajectory, steps, every: int) -> Trajectory:
    """The rollout ``steps`` sampled every ``every`` steps as a ``Trajectory``."""
    model = sm.robot.model
    data = model.createData()
    smap = StateMap(sm.model, sm.joint_qpos(), sm.joint_dof())
    rows = sorted(steps.wrenches)
    t = steps.t[rows]
    q, v, pose, twist, h = [], [], [], [], []
    for s in rows:
        qs, vs, ps, ts = smap.read(steps.qpos[s], steps.qvel[s])
        q.append(qs)
        v.append(vs)
        pose.append(ps)
        twist.append(ts)
        hg = pin.computeCentroidalMomentum(model, data, qs, vs)
        h.append(np.concatenate([hg.linear, hg.angular]))
    wrenches = np.array([steps.wrenches[s] for s in rows[:-1]])
    points = np.array([_points(sm, plan, qi, pi) for qi, pi in zip(q[:-1], pose[:-1], strict=True)])
    interval = np.minimum(np.searchsorted(plan.t, t[:-1], side="right") - 1, plan.n_intervals - 1)
    mode_index = np.asarray(plan.mode_index)[interval]
    durations = np.array([np.sum(np.diff(t)[mode_index == k]) for k in range(plan.n_stages)])
    hold_w = np.asarray(steps.wrenches[rows[-1]]) if len(plan.hold_wrenches) else np.zeros((0, 6))
    hold_p = _points(sm, plan, q[-1], pose[-1]) if len(plan.hold_wrenches) else np.zeros((0, 3))
    return plan.replace(
        t=t,
        q=np.array(q),
        v=np.array(v),
        h=np.array(h),
        object_pose=np.array(pose),
        object_twist=np.array(twist),
        wrenches=wrenches,
        contact_points=points,
        mode_index=mode_index,
        durations=durations,
        hold_wrenches=hold_w,
        hold_points=hold_p,
    )


def _points(sm: SceneModel, plan: Trajectory, q, pose) -> np.ndarray:
    """(n_interfaces, 3) the interface points at (q, box pose): frame origins, face centre."""
    model = sm.robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    out = []
    for name in plan.interfaces:
        iface = sm.scenario.interface(name)
        if iface.body == "robot":
            out.append(np.array(data.oMf[model.getFrameId(iface.frame)].translation))
        else:
            out.append(object_surface(sm.scenario, iface, pose)[0])
    return np.array(out)
