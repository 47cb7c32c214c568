"""The verdict of a rollout: did the behaviour execute? Criteria and figures.

``executed`` only when every criterion holds (thresholds below, units in brackets):

| criterion | holds when |
| --- | --- |
| ``box_on_table`` | at the end, the box rests on the goal surface: centre height within |
| | ``SURFACE_TOL`` of its top + half height, centre over the top (a floor goal: the |
| | floor, anywhere) |
| ``box_in_goal`` | at the end, the box centre lies in X_goal (``goal.region_x``, ``region_y``) |
| ``box_upright`` | at the end, the box's z axis within ``UPRIGHT_TOL`` of the world's |
| ``box_at_rest`` | at the end, the box's speed ≤ ``REST_SPEED`` |
| ``robot_stands`` | at the end, the pelvis height within ``PELVIS_TOL`` of the plan's at knot N |
| ``floor_contacts`` | throughout, no robot geometry but the soles touches the floor |
| ``table_contacts`` | throughout, no robot geometry touches the table |
| ``saturation`` | no actuator's commanded torque exceeds its effort limit for longer |
| | than ``SATURATION_S`` in a row |

"The end" is the plan's end plus the settle, with the final pose held. The *first failing
criterion* is the one whose violation began earliest (end-state criteria begin at the
end; ties in the table's order).

Figures (all [m], [rad], [s] or ratios): the largest base position and orientation
tracking errors over the plan, the largest joint error, the box's position and rotation
error against the plan at t_N, the palms' slip on the box (drift of a palm's position in
the box frame within a stage that holds it) and the soles' slip on the floor (drift of a
sole's world position within a stage that stands on it), the peak commanded-torque
ratio, the longest saturation, and the box's final position and speed.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import pinocchio as pin

from locoman.common.geometry import table_box
from locoman.common.modes import Mode
from locoman.common.reach import goal_centre_z
from locoman.common.trajectory import Trajectory
from locoman.workers.simulate.model import SceneModel
from locoman.workers.simulate.rollout import SITES, Steps
from locoman.workers.simulate.state import StateMap

SURFACE_TOL = 0.01  # [m]
UPRIGHT_TOL = np.deg2rad(5.0)  # [rad]
REST_SPEED = 0.05  # [m/s]
PELVIS_TOL = 0.05  # [m]
SATURATION_S = 0.1  # [s]
CRITERIA = (
    "box_on_table",
    "box_in_goal",
    "box_upright",
    "box_at_rest",
    "robot_stands",
    "floor_contacts",
    "table_contacts",
    "saturation",
)


@dataclass(frozen=True)
class Figures:
    """The rollout's figures (module docstring)."""

    base_position_error: float  # [m], max over the plan
    base_orientation_error: float  # [rad]
    joint_error: float  # [rad], max over joints and the plan
    box_position_error: float  # [m], at the plan's end
    box_rotation_error: float  # [rad], at the plan's end
    palm_slip: float  # [m]
    foot_slip: float  # [m]
    peak_torque_ratio: float  # max |commanded τ| / effort limit
    longest_saturation_s: float  # [s]
    box_final_speed: float  # [m/s]
    box_final_height_error: float  # [m], centre height − (table top + half height)
    pelvis_height_error: float  # [m], at the end, against the plan's knot N
    box_final_x: float  # [m]
    box_final_y: float  # [m]


@dataclass(frozen=True)
class Verdict:
    """``executed``; per criterion whether it held and when its violation began [s] (None
    = held); the first failing criterion (None when executed); the figures."""

    executed: bool
    held: dict[str, bool]
    began: dict[str, float | None]
    first_failure: str | None
    figures: Figures

    def to_dict(self) -> dict:
        return {
            "verdict": "executed" if self.executed else "failed",
            "executed": self.executed,
            "first_failure": self.first_failure,
            "criteria": dict(self.held),
            "began": dict(self.began),
            "figures": asdict(self.figures),
        }


def _angle(R: np.ndarray) -> float:
    return float(np.linalg.norm(pin.log3(R)))


def _saturation_runs(flags: np.ndarray) -> np.ndarray:
    """Per step, the longest run of consecutive saturated steps ending there over all
    actuators (n,) [steps]."""
    run = np.zeros(flags.shape[1], dtype=int)
    out = np.zeros(len(flags), dtype=int)
    for s, row in enumerate(flags):
        run = np.where(row, run + 1, 0)
        out[s] = run.max(initial=0)
    return out


def _first(flags: np.ndarray, t: np.ndarray) -> float | None:
    idx = np.flatnonzero(flags)
    return float(t[idx[0]]) if len(idx) else None


def _slips(sm: SceneModel, plan: Trajectory, steps: Steps) -> tuple[float, float]:
    """(palm slip on the box, sole slip on the floor) [m] (module docstring)."""
    sc = sm.scenario
    modes = [Mode.parse(text, sc) for text in plan.modes]
    stage = np.minimum(np.searchsorted(plan.t, steps.t, side="right") - 1, plan.n_intervals - 1)
    stage = np.asarray(plan.mode_index)[stage]
    stage[steps.t > plan.t[-1]] = plan.n_stages  # the settle: c_K
    palm, foot = 0.0, 0.0
    by_frame = {
        sc.interface(n).frame: n for n in plan.interfaces if sc.interface(n).body == "robot"
    }
    for k, mode in enumerate(modes):
        rows = np.flatnonzero(stage == k)
        if len(rows) < 2:
            continue
        for j, site in enumerate(SITES):
            name = by_frame.get(site)
            if name is None or mode[name].free:
                continue
            partner = sc.interface(mode[name].partner).body
            p = steps.sites[rows, j]
            if partner == "object":
                b = steps.qpos[rows][:, _box_adr(sm)]
                local = np.einsum("nji,nj->ni", steps.box_frame[rows], p - b)
                palm = max(palm, float(np.max(np.linalg.norm(local - local[0], axis=1))))
            else:
                foot = max(foot, float(np.max(np.linalg.norm(p[:, :2] - p[0, :2], axis=1))))
    return palm, foot


def _box_adr(sm: SceneModel) -> slice:
    adr = StateMap(sm.model, sm.joint_qpos(), sm.joint_dof()).box_qpos
    return slice(adr, adr + 3)


def judge(sm: SceneModel, plan: Trajectory, steps: Steps) -> Verdict:
    """The verdict of ``steps``, the rollout of ``plan`` in ``sm``."""
    sc, dt = sm.scenario, float(np.diff(steps.t[:2])[0]) if len(steps.t) > 1 else 1e-3
    smap = StateMap(sm.model, sm.joint_qpos(), sm.joint_dof())
    q_end, _, box_pose, box_twist = smap.read(steps.qpos[-1], steps.qvel[-1])
    R_box = steps.box_frame[-1]
    centre, half = table_box(sc)
    height_err = float(box_pose[2] - goal_centre_z(sc))
    over_top = not sc.goal_on_table or bool(np.all(np.abs(box_pose[:2] - centre[:2]) <= half[:2]))
    g = sc.goal
    in_goal = bool(
        g.region_x[0] <= box_pose[0] <= g.region_x[1]
        and g.region_y[0] <= box_pose[1] <= g.region_y[1]
    )
    tilt = float(np.arccos(np.clip(R_box[2, 2], -1.0, 1.0)))
    speed = float(np.linalg.norm(box_twist[:3]))
    pelvis_err = float(q_end[2] - plan.q[-1, 2])
    runs = _saturation_runs(steps.saturated) * dt  # [s]
    sat = float(runs.max(initial=0.0))

    # tracking over the plan
    in_plan = steps.t <= plan.t[-1] + 1e-12
    pos_err, rot_err, joint_err = 0.0, 0.0, 0.0
    from locoman.workers.simulate.controller import reference

    ref = reference(plan, sm.robot, dt, 0.0)
    for s in np.flatnonzero(in_plan)[:: max(1, int(round(0.01 / dt)))]:
        q, _, _, _ = smap.read(steps.qpos[s], steps.qvel[s])
        r = ref.q[min(s, len(ref.q) - 1)]
        pos_err = max(pos_err, float(np.linalg.norm(q[:3] - r[:3])))
        Rq = pin.Quaternion(q[6], q[3], q[4], q[5]).toRotationMatrix()
        Rr = pin.Quaternion(r[6], r[3], r[4], r[5]).normalized().toRotationMatrix()
        rot_err = max(rot_err, _angle(Rr.T @ Rq))
        joint_err = max(joint_err, float(np.max(np.abs(q[7:] - r[7:]))))
    s_end = int(np.flatnonzero(in_plan)[-1])
    _, _, box_at_n, _ = smap.read(steps.qpos[s_end], steps.qvel[s_end])
    box_pos_err = float(np.linalg.norm(box_at_n[:3] - plan.object_pose[-1, :3]))
    Rb = pin.Quaternion(*np.r_[box_at_n[6], box_at_n[3:6]]).toRotationMatrix()
    Rp = pin.Quaternion(*np.r_[plan.object_pose[-1, 6], plan.object_pose[-1, 3:6]])
    box_rot_err = _angle(Rp.normalized().toRotationMatrix().T @ Rb)
    palm, foot = _slips(sm, plan, steps)

    t_end = float(steps.t[-1])
    held = {
        "box_on_table": abs(height_err) <= SURFACE_TOL and over_top,
        "box_in_goal": in_goal,
        "box_upright": tilt <= UPRIGHT_TOL,
        "box_at_rest": speed <= REST_SPEED,
        "robot_stands": abs(pelvis_err) <= PELVIS_TOL,
        "floor_contacts": not steps.floor_links.any(),
        "table_contacts": not steps.table_links.any(),
        "saturation": sat <= SATURATION_S,
    }
    began: dict[str, float | None] = {c: (None if held[c] else t_end) for c in CRITERIA[:5]}
    began["floor_contacts"] = _first(steps.floor_links, steps.t)
    began["table_contacts"] = _first(steps.table_links, steps.t)
    began["saturation"] = None if held["saturation"] else _first(runs > SATURATION_S, steps.t)
    failing = [c for c in CRITERIA if not held[c]]
    first = min(failing, key=lambda c: (began[c], CRITERIA.index(c))) if failing else None
    figures = Figures(
        base_position_error=pos_err,
        base_orientation_error=rot_err,
        joint_error=joint_err,
        box_position_error=box_pos_err,
        box_rotation_error=box_rot_err,
        palm_slip=palm,
        foot_slip=foot,
        peak_torque_ratio=float(steps.torque_ratio.max()),
        longest_saturation_s=sat,
        box_final_speed=speed,
        box_final_height_error=height_err,
        pelvis_height_error=pelvis_err,
        box_final_x=float(box_pose[0]),
        box_final_y=float(box_pose[1]),
    )
    return Verdict(
        executed=not failing, held=held, began=began, first_failure=first, figures=figures
    )
