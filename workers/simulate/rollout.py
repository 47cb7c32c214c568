"""One rollout: a planned trajectory tracked in MuJoCo, then held for a settle time.

``simulate(traj)`` builds (or reuses) the scene's model, starts the engine at the plan's
x_0, runs the controller of ``workers.simulate.controller`` every step over the plan and
``settle`` seconds after it, and returns a ``Simulation``: the verdict with its figures
(``workers.simulate.verdict``) and the simulated motion as a trajectory file of the same
contract (``workers.simulate.record``).
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass, field

import numpy as np

from locoman.common.scenario import Scenario
from locoman.common.scenario_files import parse_scenario, scenario_digest
from locoman.common.trajectory import Trajectory
from locoman.workers.simulate.controller import default_gains, reference
from locoman.workers.simulate.model import SceneModel, build_model
from locoman.workers.simulate.retarget import PERIOD, PalmRetarget
from locoman.workers.simulate.state import StateMap

#: The controllers a rollout may use (``run_steps``).
CONTROLLERS = ("pd", "wbc")
#: Default settle time after the plan's end [s].
SETTLE_S = 1.0
#: Sampling period of the simulated trajectory file [s].
RECORD_DT = 0.01


@dataclass(frozen=True)
class Steps:
    """What the rollout recorded at every engine step (n steps).

    Attributes:
        t: time [s] (n,).
        qpos, qvel: MuJoCo state after the step (n, nq_mj), (n, nv_mj).
        saturated: per step and joint, whether the commanded torque exceeded the effort
            limit (n, n_joints).
        torque_ratio: per step, the largest |commanded torque| / effort limit (n,).
        floor_links: per step, a robot geom other than a sole touches the floor (n,).
        table_links: per step, a robot geom touches the table (n,).
        sites: per step, the sole and palm sites' world positions (n, 4, 3).
        box_frame: per step, the box's world rotation (n, 3, 3).
        wrenches: per recorded sample, per active interface, the contact wrench on the
            interface's own body (force, moment about its site) [N, N·m].
    """

    t: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray
    saturated: np.ndarray
    torque_ratio: np.ndarray
    floor_links: np.ndarray
    table_links: np.ndarray
    sites: np.ndarray
    box_frame: np.ndarray
    wrenches: dict[int, np.ndarray] = field(default_factory=dict)


@functools.lru_cache(maxsize=8)
def _scene_model(digest: str, text: str) -> SceneModel:
    return build_model(parse_scenario(text))


def scene_model(scenario_text: str) -> SceneModel:
    """The compiled model of a scenario's TOML text (cached per digest)."""
    return _scene_model(scenario_digest(scenario_text), scenario_text)


SITES = ("left_sole", "right_sole", "left_palm", "right_palm")


def run_steps(
    sm: SceneModel,
    traj: Trajectory,
    settle: float,
    record_every: int,
    retarget: bool = True,
    controller: str = "pd",
) -> Steps:
    """Roll ``traj`` out in ``sm`` and record every step (``Steps``). ``controller``:
    ``pd`` (the default: the plan's torques plus joint PD, ``workers.simulate.controller``)
    or ``wbc`` (the experimental whole-body QP, ``workers.simulate.wbc``);
    ``retarget=False`` drops the palm retargeting."""
    import mujoco

    from locoman.workers.simulate.record import contact_wrenches

    m = sm.model
    d = mujoco.MjData(m)
    robot = sm.robot
    smap = StateMap(m, sm.joint_qpos(), sm.joint_dof())
    ref = reference(traj, robot, m.opt.timestep, settle)
    gains = default_gains(robot)
    kp = np.array([gains[n][0] for n in robot.joint_names])
    kv = np.array([gains[n][1] for n in robot.joint_names])
    effort = np.asarray(robot.model.effortLimit)[6:]
    act = sm.actuators()
    qadr, dadr = smap.joint_qpos, smap.joint_dof
    # ctrl such that kp·ctrl − kp·q − kv·q̇ = τ_ff + kp (q_ref − q) + kv (v_ref − q̇)
    ctrl = ref.q[:, 7:] + (ref.tau[:, 6:] + kv * ref.v[:, 6:]) / kp

    smap.write(d, traj.q[0], traj.v[0], traj.object_pose[0], traj.object_twist[0])
    mujoco.mj_forward(m, d)
    n = len(ref.t)
    floor, table = sm.geom("floor"), sm.geom("table")
    soles = {sm.geom("left_sole"), sm.geom("right_sole")}
    robot_geoms = np.zeros(m.ngeom, dtype=bool)
    box_body = sm.body("box")
    robot_geoms[[g for g in range(m.ngeom) if m.geom_bodyid[g] not in (0, box_body)]] = True
    not_sole = robot_geoms.copy()
    not_sole[list(soles)] = False
    site_ids = [m.site(s).id for s in SITES]

    out = Steps(
        t=ref.t.copy(),
        qpos=np.empty((n, m.nq)),
        qvel=np.empty((n, m.nv)),
        saturated=np.zeros((n, len(act)), dtype=bool),
        torque_ratio=np.zeros(n),
        floor_links=np.zeros(n, dtype=bool),
        table_links=np.zeros(n, dtype=bool),
        sites=np.empty((n, len(SITES), 3)),
        box_frame=np.empty((n, 3, 3)),
    )
    if controller not in CONTROLLERS:
        raise ValueError(f"unknown controller {controller!r}; valid: {', '.join(CONTROLLERS)}")
    palms = PalmRetarget(robot, traj) if retarget else None
    qp = None
    if controller == "wbc":
        from locoman.workers.simulate.wbc import WholeBodyQP  # needs proxsuite

        qp = WholeBodyQP(robot, traj, effort)
    offset = np.zeros(len(qadr))
    squeeze = np.zeros(robot.model.nv)
    tau = np.zeros(len(qadr))
    dt = m.opt.timestep
    for s in range(n):
        if s % PERIOD == 0 and (palms is not None or qp is not None):
            q_sim, v_sim, box_sim, _ = smap.read(d.qpos, d.qvel)
            q_cmd = ref.q[s]
            if palms is not None:
                q_cmd, squeeze = palms.correct(ref.t[s], PERIOD * dt, q_sim, box_sim, ref.q[s])
            offset = q_cmd[7:] - ref.q[s, 7:] + squeeze[6:] / kp
            if qp is not None:
                tau = qp.torque(ref.t[s], q_sim, v_sim, q_cmd, ref.v[s], squeeze)
        if qp is not None:  # the servo delivers τ: kp (ctrl − q) − kv q̇ = τ
            ctrl_s = d.qpos[qadr] + (tau + kv * d.qvel[dadr]) / kp
        else:
            ctrl_s = ctrl[s] + offset
        u = kp * (ctrl_s - d.qpos[qadr]) - kv * d.qvel[dadr]
        ratio = np.abs(u) / effort
        out.saturated[s] = ratio > 1.0
        out.torque_ratio[s] = ratio.max()
        d.ctrl[act] = ctrl_s
        if s:  # row 0 is the initial state
            mujoco.mj_step(m, d)
        out.qpos[s], out.qvel[s] = d.qpos, d.qvel
        out.sites[s] = d.site_xpos[site_ids]
        out.box_frame[s] = d.xmat[box_body].reshape(3, 3)
        if d.ncon:
            g = d.contact.geom[: d.ncon]
            on_floor = (g[:, 0] == floor) & not_sole[g[:, 1]] | (g[:, 1] == floor) & not_sole[
                g[:, 0]
            ]
            on_table = (g[:, 0] == table) & robot_geoms[g[:, 1]] | (g[:, 1] == table) & robot_geoms[
                g[:, 0]
            ]
            out.floor_links[s], out.table_links[s] = on_floor.any(), on_table.any()
        if s % record_every == 0:
            out.wrenches[s] = contact_wrenches(sm, d, traj.interfaces)
    return out


@dataclass(frozen=True)
class Simulation:
    """The outcome of one rollout.

    Attributes:
        verdict: ``workers.simulate.verdict.Verdict`` (executed, criteria, figures).
        trajectory: the simulated motion in the trajectory-file contract, sampled every
            ``RECORD_DT`` over the plan and the settle (the settle is part of the last
            stage, whose duration grows by it).
        wall_time_s: wall time of the rollout [s] (model build excluded when cached).
    """

    verdict: object
    trajectory: Trajectory
    wall_time_s: float


def simulate(
    traj: Trajectory,
    *,
    settle: float = SETTLE_S,
    scenario: Scenario | None = None,
    controller: str = "pd",
):
    """Roll the plan ``traj`` out in MuJoCo and judge it (module docstring)."""
    from locoman.workers.simulate.record import simulated_trajectory
    from locoman.workers.simulate.verdict import judge

    if not (np.isfinite(settle) and settle >= 0):
        raise ValueError(f"settle must be a non-negative time [s], got {settle!r}")
    t0 = time.perf_counter()
    sm = scene_model(traj.scenario) if scenario is None else build_model(scenario)
    every = max(1, int(round(RECORD_DT / sm.model.opt.timestep)))
    steps = run_steps(sm, traj, settle, every, controller=controller)
    sim_traj = simulated_trajectory(sm, traj, steps, every)
    verdict = judge(sm, traj, steps)
    return Simulation(verdict=verdict, trajectory=sim_traj, wall_time_s=time.perf_counter() - t0)
