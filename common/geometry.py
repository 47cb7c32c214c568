"""Face frames of boxes (the object, the table) and passive patches, in NumPy.

Every interface is a frame whose z axis is the outward normal of its surface,
with patch half extents [m] along the frame's x and y (``inf`` for the floor).
Shared by the NLPs (which rebuild the same frames in CasADi) and the checkers.
"""

from __future__ import annotations

import numpy as np

from locoman.common.scenario import Interface, Scenario

# Face frames in the box (or table) frame: rows of R; columns x, y, z with z the outward normal.
FACE_AXES: dict[str, np.ndarray] = {
    "+x": np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0]], dtype=float),
    "-x": np.array([[0, 0, -1], [1, 0, 0], [0, -1, 0]], dtype=float),
    "+y": np.array([[0, 1, 0], [0, 0, 1], [1, 0, 0]], dtype=float),
    "-y": np.array([[0, -1, 0], [0, 0, -1], [1, 0, 0]], dtype=float),
    "+z": np.eye(3),
    "-z": np.array([[1, 0, 0], [0, -1, 0], [0, 0, -1]], dtype=float),
}
AXIS = {"x": 0, "y": 1, "z": 2}


def face_frame(face: str, half) -> tuple[np.ndarray, np.ndarray, tuple[float, float]]:
    """Origin [m], rotation and patch half extents [m] of a box face, in the box frame."""
    half = np.asarray(half, dtype=float)
    R = FACE_AXES[face]
    axis = AXIS[face[1]]
    origin = np.zeros(3)
    origin[axis] = half[axis] * (1.0 if face[0] == "+" else -1.0)
    return origin, R, (float(np.abs(R[:, 0]) @ half), float(np.abs(R[:, 1]) @ half))


def table_box(scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """Centre [m] and half extents [m] of the table as an axis-aligned box on the floor."""
    t = scenario.table
    return (np.array([*t.center_xy, t.top / 2]), np.array(t.size) / 2)


def passive_patch(scenario: Scenario, iface: Interface) -> tuple[float, float]:
    """Patch half extents [m] of a passive interface (``inf`` for the floor)."""
    if iface.body == "floor":
        return (np.inf, np.inf)
    half = np.array(scenario.box.size if iface.body == "object" else scenario.table.size) / 2
    return face_frame(iface.face, half)[2]


def fixed_surface(scenario: Scenario, iface: Interface) -> tuple[np.ndarray, np.ndarray]:
    """World frame (p [m], R) of the floor or a table face."""
    if iface.body == "floor":
        return np.zeros(3), np.eye(3)
    center, half = table_box(scenario)
    origin, R, _ = face_frame(iface.face, half)
    return center + origin, R


def object_surface(scenario: Scenario, iface: Interface, pose) -> tuple[np.ndarray, np.ndarray]:
    """World frame (p [m], R) of a face of the box at ``pose`` (p [3], quat x y z w)."""
    pose = np.asarray(pose, dtype=float)
    Rb = quat_to_matrix(pose[3:7])
    origin, R, _ = face_frame(iface.face, np.asarray(scenario.box.size) / 2)
    return pose[:3] + Rb @ origin, Rb @ R


def quat_to_matrix(quat) -> np.ndarray:
    """Rotation matrix of a unit quaternion ``x y z w``."""
    x, y, z, w = np.asarray(quat, dtype=float)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def yaw_quat(yaw: float) -> np.ndarray:
    """Quaternion ``x y z w`` of a rotation by ``yaw`` [rad] about world z."""
    return np.array([0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2)])
