"""The hold of c_K at the last knot: the goal mode's own contacts keep the robot at rest.

A trajectory enters its goal mode c_K at the last knot N and ends there, so without a
check of its own c_K would be a label: a goal mode that lifts a foot or lets go of the
box would be "shown" by a solution in which that foot still carries the robot. With
the robot at rest (``[goal] robot_at_rest``, v_N = 0) the file's ``hold_wrenches``
(and ``hold_points``) must be the static equilibrium of the robot in c_K:

* RNEA(q_N, v_N, 0) − Σ_k J_k(q_N)ᵀ w_k = 0 on the floating-base rows
  (``hold_rnea_base``) and the joint rows within ``model.effortLimit``
  (``hold_torque_limit``);
* a *placed* box (``common.end_state.Arrival``) at rest under its c_K contacts:
  Σ f + m g = 0 and Σ τ + (p − x) × f = 0 (``hold_object``); a landed box still
  slides, so its own contacts are not judged, and a robot interface c_K puts on it
  must carry nothing (``hold_object`` too: the robot cannot lean on a sliding box);
* every interface c_K frees carries no wrench, every contact of c_K sits at its frame
  origin inside the contact wrench cone of its own patch (the interval checks'
  ``free_wrench`` … ``torsion``, "hold" in their location); a ``slide`` contact of
  c_K rests, so it carries no tangential force (``sliding_friction`` with v_t = 0).

A file without the hold fails ``hold``: it does not show that c_K holds.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from locoman.common.end_state import Arrival, arrival
from locoman.workers.validate.contacts import check_contact_wrench, sliding_at
from locoman.workers.validate.dynamics import box_wrenches, record_torques
from locoman.workers.validate.kinematics import Scene
from locoman.workers.validate.report import Recorder

CHECKS = ("hold", "hold_rnea_base", "hold_torque_limit", "hold_object")


def check_hold(s: Scene, rec: Recorder, force_floor: float) -> None:
    """The static equilibrium of c_K at knot N (module docstring)."""
    traj, sc = s.traj, s.scenario
    for check in CHECKS:
        rec.touch(check)
    if not sc.goal.robot_at_rest:
        return  # a robot still moving at the end is not held by statics
    if traj.hold_wrenches.shape[0] == 0:
        rec.fail("hold", "no hold_wrenches: the file does not show that c_K holds the robot")
        return
    n, last = traj.n_intervals, s.modes[-1]
    col = s.col

    def wrench(name):
        return traj.hold_wrenches[col(name)]

    def point(name):
        return traj.hold_points[col(name)]

    where = f"hold (knot {n}, c_K)"
    model = s.robot.model
    data = model.createData()
    q = traj.q[n]
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    tau = np.array(pin.rnea(model, data, q, traj.v[n], np.zeros(model.nv)))
    for name in s.robot_interfaces:
        fid = model.getFrameId(sc.interface(name).frame)
        tau -= s.point_jacobian(data, fid, point(name)).T @ wrench(name)
    record_torques(s, rec, tau, where, prefix="hold_")
    placed = arrival(s.modes, sc) is Arrival.PLACED
    if placed:
        pose = traj.object_pose[n]
        force, moment = sc.box.mass * s.gravity, np.zeros(3)
        for w, p in box_wrenches(s, last, wrench, point):
            force = force + w[:3]
            moment = moment + w[3:] + np.cross(p - pose[:3], w[:3])
        rec.add("hold_object", np.max(np.abs(np.concatenate([force, moment]))), where)
    for st in last.states:
        on_box = sc.interface(st.interface).body == "object"
        if on_box and not placed:
            continue  # the landed box's own contacts are not part of the robot's hold
        if not placed and not st.free and sc.interface(st.partner).body == "object":
            w = wrench(st.interface)  # the robot leaning on a box that still slides
            rec.add("hold_object", float(np.max(np.abs(w))), f"{where}, {st.interface}")
        w, p = wrench(st.interface), point(st.interface)
        check_contact_wrench(s, rec, st, w, p, n, f"{where}, {st.interface}", force_floor)
        if not st.free and st.type == "slide":  # at rest: no slip, so no friction
            Rp = s.interface_frame(st.partner, n)[1]
            sliding_at(s, rec, st, w, Rp, np.zeros(2), f"{where}, {st.interface}")
