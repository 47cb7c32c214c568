"""Loading the Unitree G1 (``example-robot-data``) as a pinocchio model with our
contact frames, a standing reference posture and optional locked joints."""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from locoman.common.errors import ModelError
from locoman.common.robot.urdf import URDF_RELPATH, urdf_path  # noqa: F401 - re-exported

#: Sole plane below ``*_ankle_roll_link``'s origin [m] (mesh: z_min = −0.0354; the
#: URDF's four 5 mm contact spheres sit at z = −0.03, bottoms at −0.035).
SOLE_DEPTH = 0.035
#: Sole patch in the ankle-roll frame [m]: mesh bottom spans x −0.066…0.142, y ±0.038.
SOLE_X = (-0.066, 0.142)
SOLE_HALF_Y = 0.038
#: Palm surface offset from the ``*_rubber_hand`` origin along ∓y [m] (mesh: the flat
#: palm face lies at |y| = 0.0085…0.016, area-weighted mean 0.0116; 0.013 is its outer part).
PALM_OFFSET = 0.013
#: Palm patch in the hand frame [m]: the flat face's 10–90 % area extents of both hands
#: (``common.robot.hands.flat_face``: left x 0.012…0.079, right x 0.0155…0.079, both
#: |z| ≤ 0.0217), rounded to x 0.015…0.078, |z| ≤ 0.021: a 6.3 × 4.2 cm patch.
PALM_X = (0.015, 0.078)
PALM_HALF_Z = 0.021

# Contact frames: (name, parent body frame, translation, rotation columns x, y, z).
# Every contact frame's z axis is the *outward normal* of its surface, x points
# forward along the foot / along the hand.
_R_SOLE = np.array([[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]])  # z down, x forward
_R_LPALM = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])  # z = −y_hand
_R_RPALM = np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]])  # z = +y_hand
_SOLE_P = [0.5 * (SOLE_X[0] + SOLE_X[1]), 0.0, -SOLE_DEPTH]
_CONTACT_FRAMES = (
    ("left_sole", "left_ankle_roll_link", _SOLE_P, _R_SOLE),
    ("right_sole", "right_ankle_roll_link", _SOLE_P, _R_SOLE),
    ("left_palm", "left_rubber_hand", [0.5 * sum(PALM_X), -PALM_OFFSET, 0.0], _R_LPALM),
    ("right_palm", "right_rubber_hand", [0.5 * sum(PALM_X), PALM_OFFSET, 0.0], _R_RPALM),
)
#: Half extents (along the contact frame's x, y) [m] of each contact patch.
CONTACT_PATCHES: dict[str, tuple[float, float]] = {
    "left_sole": (0.5 * (SOLE_X[1] - SOLE_X[0]), SOLE_HALF_Y),
    "right_sole": (0.5 * (SOLE_X[1] - SOLE_X[0]), SOLE_HALF_Y),
    "left_palm": (0.5 * (PALM_X[1] - PALM_X[0]), PALM_HALF_Z),
    "right_palm": (0.5 * (PALM_X[1] - PALM_X[0]), PALM_HALF_Z),
}


def package_dir() -> Path:
    """Directory that ``package://example-robot-data/...`` mesh URIs resolve against."""
    return urdf_path().parents[4]


@dataclass(frozen=True, eq=False)
class RobotModel:
    """The G1 as loaded by :func:`load_robot` (treat as immutable).

    Attributes:
        model: pinocchio free-flyer model (reduced if joints are locked), with the
            contact frames ``left_sole``, ``right_sole``, ``left_palm``, ``right_palm``.
        q_standing: reference configuration [nq]: all joints 0, identity base
            quaternion, pelvis height [m] that puts both soles on z = 0.
        frames: names of all frames of ``model``.
        contact_frames: the four contact frame names.
        contact_patches: frame → patch half extents (along frame x, y) [m].
        locked_joints: the joints locked at 0.
        mass: total mass [kg].
        collision: the robot's collision spheres (``common.robot.collision``).
    """

    model: pin.Model
    q_standing: np.ndarray
    frames: tuple[str, ...]
    contact_frames: tuple[str, ...]
    contact_patches: dict[str, tuple[float, float]]
    locked_joints: tuple[str, ...]
    mass: float
    collision: tuple = field(default=())

    @property
    def nq(self) -> int:
        return self.model.nq

    @property
    def nv(self) -> int:
        return self.model.nv

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Actuated joint names in configuration order (no ``universe``/``root_joint``)."""
        return tuple(self.model.names[2:])


def _full_model() -> pin.Model:
    model = pin.buildModelFromUrdf(str(urdf_path()), pin.JointModelFreeFlyer())
    for name, parent, p, R in _CONTACT_FRAMES:
        pf = model.frames[model.getFrameId(parent)]
        placement = pf.placement * pin.SE3(R, np.array(p, dtype=float))
        model.addFrame(
            pin.Frame(
                name, pf.parentJoint, model.getFrameId(parent), placement, pin.FrameType.OP_FRAME
            )
        )
    return model


@functools.lru_cache(maxsize=16)
def _load(locked: tuple[str, ...]) -> RobotModel:
    from locoman.common.robot.primitives import robot_spheres

    model = _full_model()
    valid = list(model.names[2:])
    unknown = [j for j in locked if j not in valid]
    if unknown:
        raise ModelError(f"cannot lock unknown joint(s) {unknown}; valid joints: {valid}")
    if locked:
        ids = [model.getJointId(j) for j in locked]
        model = pin.buildReducedModel(model, ids, pin.neutral(model))
    q = pin.neutral(model)
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    z = [data.oMf[model.getFrameId(f)].translation[2] for f in ("left_sole", "right_sole")]
    q[2] = -0.5 * (z[0] + z[1])
    q.setflags(write=False)
    return RobotModel(
        model=model,
        q_standing=q,
        frames=tuple(f.name for f in model.frames),
        contact_frames=tuple(c[0] for c in _CONTACT_FRAMES),
        contact_patches=dict(CONTACT_PATCHES),
        locked_joints=locked,
        mass=float(sum(Y.mass for Y in model.inertias)),
        collision=robot_spheres(model),
    )


def load_robot(locked_joints: Sequence[str] = ()) -> RobotModel:
    """Load the G1 with contact frames, optionally locking joints at 0 (cached).

    Args:
        locked_joints: joint names (e.g. ``"left_wrist_yaw_joint"``) to remove with
            ``pin.buildReducedModel`` at angle 0. Order does not matter.

    Raises:
        ModelError: unknown joint name (the message lists valid ones) or missing URDF.
    """
    if isinstance(locked_joints, str):
        locked_joints = (locked_joints,)
    return _load(tuple(sorted(set(locked_joints))))
