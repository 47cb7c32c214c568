"""``validate``: the independent numeric check of a trajectory (pinocchio + coal only).

Runs, in order: structure (model and scenario agree with the file), finite values,
stage durations, unit quaternions, integration, centroidal momentum and its rate,
RNEA base rows and torque limits, box Newton–Euler, joint limits, contact geometry
and sticking, contact wrenches, sliding friction, collision, the goal and the hold of
c_K at the last knot (``hold``). Structure or non-finite failures stop early (the other checks would
be meaningless).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from locoman.common.errors import LocomanError, TrajectoryError
from locoman.common.modes import Mode
from locoman.common.robot import RobotModel, load_robot
from locoman.common.scenario import Scenario
from locoman.common.trajectory import FLOAT_FIELDS, Trajectory
from locoman.workers.validate import contacts, dynamics, hold, scene
from locoman.workers.validate.kinematics import Scene
from locoman.workers.validate.report import Recorder, ValidationReport, tolerances

G = 9.81  # [m/s²], the scale of the force tolerances


def validate(
    traj: Trajectory,
    scenario: Scenario | None = None,
    *,
    robot: RobotModel | None = None,
    tolerance_overrides: Mapping[str, float] | None = None,
) -> ValidationReport:
    """Check ``traj`` against physics and its scenario; see docs/trajectory.md.

    Args:
        traj: the trajectory (file contract of docs/trajectory.md).
        scenario: defaults to the scenario embedded in ``traj``.
        robot: defaults to ``load_robot(scenario.robot.locked_joints)``.
        tolerance_overrides: check name → absolute tolerance, replacing the defaults.

    Raises:
        TrajectoryError: the embedded scenario cannot be parsed.
    """
    if scenario is None:
        try:
            scenario = traj.scenario_obj()
        except LocomanError as exc:
            raise TrajectoryError(f"trajectory scenario: {exc}") from None
    robot = robot or load_robot(scenario.robot.locked_joints)
    tol = tolerances(robot.mass * G, scenario.box.mass * G)
    unknown = set(tolerance_overrides or ()) - set(tol)
    if unknown:
        raise TrajectoryError(f"unknown tolerance(s) {sorted(unknown)}; valid: {sorted(tol)}")
    tol.update(tolerance_overrides or {})
    rec = Recorder(tol)
    modes = _structure(traj, scenario, robot, rec)
    if modes is None or not _finite(traj, rec):
        return rec.report()
    _durations(traj, rec)
    _quaternions(traj, rec)
    s = Scene(traj, scenario, robot, modes)
    dynamics.check_integration(s, rec)
    dynamics.check_momentum(s, rec)
    dynamics.check_rnea(s, rec)
    dynamics.check_object(s, rec)
    dynamics.check_limits(s, rec)
    contacts.check_contact_geometry(s, rec)
    contacts.check_wrenches(s, rec, force_floor=tol["normal_force"])
    contacts.check_sliding(s, rec)
    scene.check_collision(s, rec)
    scene.check_goal(s, rec)
    hold.check_hold(s, rec, force_floor=tol["normal_force"])
    return rec.report()


def _structure(traj: Trajectory, sc: Scenario, robot: RobotModel, rec: Recorder):
    """Model sizes, interface list and modes agree with the scenario; returns the modes."""
    problems = []
    if traj.q.shape[1] != robot.nq or traj.v.shape[1] != robot.nv:
        problems.append(
            f"q/v have {traj.q.shape[1]}/{traj.v.shape[1]} columns, the model nq/nv = "
            f"{robot.nq}/{robot.nv}"
        )
    if traj.joint_names and tuple(traj.joint_names) != robot.joint_names:  # () = not recorded
        problems.append(
            f"joint_names {list(traj.joint_names)} != the model's (pinocchio order) "
            f"{list(robot.joint_names)}"
        )
    if tuple(traj.interfaces) != tuple(sc.active):
        problems.append(
            f"interfaces {list(traj.interfaces)} != scenario's active {list(sc.active)}"
        )
    modes = []
    for k, text in enumerate(traj.modes):
        try:
            modes.append(Mode.parse(text, sc))
        except LocomanError as exc:
            problems.append(f"mode {k}: {exc}")
    if problems:
        rec.fail("structure", "; ".join(problems))
        return None
    rec.touch("structure")
    return tuple(modes)


def _finite(traj: Trajectory, rec: Recorder) -> bool:
    bad = [n for n in FLOAT_FIELDS if not np.all(np.isfinite(getattr(traj, n)))]
    if bad:
        rec.fail("finite", "non-finite values in " + ", ".join(bad))
        return False
    rec.touch("finite")
    return True


def _durations(traj: Trajectory, rec: Recorder) -> None:
    """Σ_{i in stage k} dt_i = T_k."""
    dt = traj.dt
    for k in range(traj.n_stages):
        total = float(dt[traj.mode_index == k].sum())
        rec.add("durations", abs(total - traj.durations[k]), f"stage {k}")


def _quaternions(traj: Trajectory, rec: Recorder) -> None:
    """| |quat| − 1 | of the robot base and the box at every knot."""
    for label, quats in (("base", traj.q[:, 3:7]), ("box", traj.object_pose[:, 3:7])):
        err = np.abs(np.linalg.norm(quats, axis=1) - 1.0)
        i = int(np.argmax(err))
        rec.add("quaternion_norm", err[i], f"knot {i}, {label}")
