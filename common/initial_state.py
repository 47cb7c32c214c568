"""x_init: the configuration every prefix starts from (paper Sec. II-B).

The robot stands in its reference posture (``RobotModel.q_standing``: all joints 0,
both soles on z = 0) at ``robot.base_xy`` / ``base_yaw``; the box is at its
``object.initial_position`` / ``initial_yaw``. Shared by problem (8), problem (10),
the simulator and the door checks (``common.door``), so all of them start from the
same numbers.
"""

from __future__ import annotations

import numpy as np

from locoman.common.geometry import yaw_quat
from locoman.common.robot import load_robot
from locoman.common.scenario import Scenario

Config = tuple[np.ndarray, np.ndarray]  # (q [nq], object pose [7]: p [m], quat x y z w)


def initial_configuration(scenario: Scenario) -> Config:
    """x_init: the standing robot at ``robot.base_xy``/``base_yaw`` and the box's initial pose."""
    robot = load_robot(scenario.robot.locked_joints)
    q = np.array(robot.q_standing, dtype=float)
    q[0:2] = scenario.robot.base_xy
    q[3:7] = yaw_quat(scenario.robot.base_yaw)
    obj = np.concatenate([scenario.box.initial_position, yaw_quat(scenario.box.initial_yaw)])
    return q, obj
