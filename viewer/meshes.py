"""The G1's visual meshes (example-robot-data) for the playback, decimated once per process.

pinocchio reads the URDF's visual geometry (the meshes load through coal), every mesh
is decimated to at most ``max_faces`` triangles with fast-simplification (quadric
error), and ``placements`` gives each mesh's world pose for a configuration of the
*full* model. A trajectory's columns are mapped onto the full model by joint name, so
a file of a reduced model (locked joints) plays too: locked joints stay at 0.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from locoman.common.errors import TrajectoryError
from locoman.common.robot.loading import package_dir, urdf_path
from locoman.common.trajectory import BASE_NQ, Trajectory

#: Triangle budget per link mesh: ~50 kB of vertices and faces in the page per link.
MAX_FACES = 1200


@dataclass(frozen=True, eq=False)
class LinkMesh:
    """One visual mesh: vertices [m] in its geometry frame, triangles, URDF colour (RGBA)."""

    name: str
    vertices: np.ndarray
    faces: np.ndarray
    color: tuple[float, float, float, float]


@dataclass(frozen=True, eq=False)
class VisualRobot:
    """The full free-flyer G1 with its decimated visual meshes."""

    model: pin.Model
    geometry: pin.GeometryModel
    meshes: tuple[LinkMesh, ...]

    def full_configuration(self, q: np.ndarray, joint_names: tuple[str, ...]) -> np.ndarray:
        """Rows of ``q`` (base, then ``joint_names``) on this full model (see below)."""
        return full_configuration(self.model, q, joint_names)

    def placements(self, q_full: np.ndarray) -> np.ndarray:
        """World poses (n_meshes, 4, 4) of every mesh at a full-model configuration."""
        data = self.model.createData()
        gdata = pin.GeometryData(self.geometry)
        pin.forwardKinematics(self.model, data, q_full)
        pin.updateGeometryPlacements(self.model, data, self.geometry, gdata)
        return np.array([gdata.oMg[k].homogeneous for k in range(len(self.meshes))])


def full_configuration(model: pin.Model, q: np.ndarray, joint_names) -> np.ndarray:
    """Map rows of ``q`` (columns: base, then ``joint_names``) onto the full ``model``.

    Joints absent from ``joint_names`` (locked in a reduced model) stay at 0.
    """
    q = np.atleast_2d(np.asarray(q, dtype=float))
    out = np.tile(pin.neutral(model), (len(q), 1))
    out[:, :BASE_NQ] = q[:, :BASE_NQ]
    for col, name in enumerate(joint_names, start=BASE_NQ):
        if not model.existJointName(name):
            raise TrajectoryError(f"joint_names: {name!r} is not a joint of the G1 model")
        out[:, model.joints[model.getJointId(name)].idx_q] = q[:, col]
    return out


@functools.lru_cache(maxsize=2)
def visual_robot(max_faces: int = MAX_FACES) -> VisualRobot:
    """Load the G1's visual model and decimate its meshes (cached per process)."""
    model, geometry = pin.buildModelsFromUrdf(
        str(urdf_path()),
        str(package_dir()),
        pin.JointModelFreeFlyer(),
        geometry_types=pin.GeometryType.VISUAL,
    )
    meshes = tuple(_mesh(g, max_faces) for g in geometry.geometryObjects)
    return VisualRobot(model=model, geometry=geometry, meshes=meshes)


def _mesh(geom: pin.GeometryObject, max_faces: int) -> LinkMesh:
    bvh = geom.geometry
    vertices = np.asarray(bvh.vertices(), dtype=np.float64)
    faces = np.array(
        [[bvh.tri_indices(i)[j] for j in range(3)] for i in range(bvh.num_tris)], dtype=np.int64
    )
    vertices, faces = decimate(vertices, faces, max_faces)
    color = tuple(float(c) for c in geom.meshColor)
    return LinkMesh(geom.name, vertices.astype(np.float32), faces.astype(np.uint32), color)


def decimate(vertices: np.ndarray, faces: np.ndarray, max_faces: int):
    """Quadric decimation to at most ~``max_faces`` triangles (unchanged if already below)."""
    if len(faces) <= max_faces:
        return vertices, faces
    import fast_simplification

    reduction = 1.0 - max_faces / len(faces)
    v, f = fast_simplification.simplify(
        vertices.astype(np.float32), faces.astype(np.int32), target_reduction=reduction
    )
    return np.asarray(v, dtype=np.float64), np.asarray(f, dtype=np.int64)


def trajectory_joint_names(traj: Trajectory) -> tuple[str, ...]:
    """``traj.joint_names``, or (a file without the field) the scenario model's order."""
    if traj.joint_names:
        return traj.joint_names
    from locoman.common.robot import load_robot

    names = load_robot(traj.scenario_obj().robot.locked_joints).joint_names
    if len(names) != traj.q.shape[1] - BASE_NQ:
        raise TrajectoryError(
            f"the file records no joint_names and its {traj.q.shape[1]} q columns do not "
            f"match the scenario's model (nq = {len(names) + BASE_NQ})"
        )
    return names
