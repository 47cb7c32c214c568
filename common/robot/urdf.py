"""The G1 URDF file: where the example-robot-data wheel keeps it and which joints it has.

Neither needs pinocchio, so the coordinator can check a scenario's
``robot.locked_joints`` at the door (``locoman submit``/``run``) without loading the
model: the movable joints of the URDF are exactly the joints of the pinocchio model
(tests/common/test_robot_loading.py compares them).
"""

from __future__ import annotations

import functools
import importlib.metadata
import xml.etree.ElementTree as ET
from pathlib import Path

from locoman.common.errors import ModelError, ScenarioError

URDF_RELPATH = (
    "cmeel.prefix/share/example-robot-data/robots/g1_description/urdf/g1_29dof_rev_1_0.urdf"
)
_MOVABLE = ("revolute", "continuous", "prismatic")


def urdf_path() -> Path:
    """Path of ``g1_29dof_rev_1_0.urdf`` inside the installed example-robot-data wheel."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError as exc:
        raise ModelError("the example-robot-data package is not installed") from exc
    path = Path(dist.locate_file(URDF_RELPATH))
    if not path.is_file():
        raise ModelError(f"G1 URDF not found at {path}")
    return path


@functools.lru_cache(maxsize=1)
def joint_names() -> tuple[str, ...]:
    """The movable joints of the G1 URDF, in file order (= pinocchio's ``model.names[2:]``)."""
    try:
        root = ET.parse(urdf_path()).getroot()
    except ET.ParseError as exc:
        raise ModelError(f"G1 URDF {urdf_path()}: {exc}") from None
    return tuple(j.get("name") for j in root.iter("joint") if j.get("type") in _MOVABLE)


def check_locked_joints(scenario) -> None:
    """Every name in the scenario's ``robot.locked_joints`` is a joint of the robot model."""
    valid = joint_names()
    unknown = [j for j in scenario.robot.locked_joints if j not in valid]
    if unknown:
        raise ScenarioError(
            f"{scenario.source}: robot.locked_joints: unknown joint(s) {', '.join(unknown)}; "
            f"valid: {', '.join(valid)}"
        )
