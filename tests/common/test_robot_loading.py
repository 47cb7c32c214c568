"""Loading the G1: standing posture, contact frames, locked joints."""

import numpy as np
import pinocchio as pin
import pytest

from locoman.common.errors import ModelError
from locoman.common.robot import load_robot


def placements(robot, q):
    m, d = robot.model, robot.model.createData()
    pin.framesForwardKinematics(m, d, q)
    return {f: d.oMf[m.getFrameId(f)] for f in robot.contact_frames}


def test_model_sizes_and_mass():
    """The G1 has nq 36, nv 35 and 33.34 kg, and loading is cached."""
    robot = load_robot()
    assert (robot.nq, robot.nv) == (36, 35)
    assert robot.mass == pytest.approx(33.34, abs=0.01)
    assert load_robot() is robot


def test_standing_soles_flat_on_floor():
    """At q_standing both soles lie on z = 0 with their z axes pointing down."""
    robot = load_robot()
    assert robot.q_standing[2] == pytest.approx(0.792, abs=1e-3)
    M = placements(robot, robot.q_standing)
    for side, y in (("left", 0.1185), ("right", -0.1185)):
        sole = M[f"{side}_sole"]
        assert sole.translation == pytest.approx([0.038, y, 0.0], abs=1e-4)
        assert sole.rotation[:, 2] == pytest.approx([0, 0, -1], abs=1e-12)
        assert sole.rotation[:, 0] == pytest.approx([1, 0, 0], abs=1e-12)


def test_palm_normals_point_inward_at_zero_posture():
    """With all joints 0 the left palm faces −y of its hand (toward the right hand)."""
    robot = load_robot()
    M = placements(robot, robot.q_standing)
    assert M["left_palm"].rotation[:, 2] == pytest.approx([0, -1, 0], abs=1e-3)
    assert M["right_palm"].rotation[:, 2] == pytest.approx([0, 1, 0], abs=1e-3)
    gap = M["left_palm"].translation[1] - M["right_palm"].translation[1]
    assert 0 < gap < 0.4
    assert robot.contact_patches["left_sole"] == pytest.approx((0.104, 0.038))


def test_locked_joints_reduce_model():
    """Locking joints removes them from q; order and duplicates do not matter."""
    robot = load_robot(["left_wrist_yaw_joint", "left_wrist_pitch_joint"])
    assert robot.nq == 34 and "left_wrist_yaw_joint" not in robot.joint_names
    assert load_robot(["left_wrist_pitch_joint", "left_wrist_yaw_joint"] * 2) is robot
    assert "left_palm" in robot.frames
    np.testing.assert_allclose(robot.q_standing[2], load_robot().q_standing[2], atol=1e-12)


def test_unknown_locked_joint_raises():
    """An unknown joint name is a ModelError that lists the valid joints."""
    with pytest.raises(ModelError, match="waist_yaw_joint"):
        load_robot(["no_such_joint"])


def test_palm_patch_lies_on_the_rubber_hands_flat_face():
    """The palm frames and the scenarios' palm patches sit inside both rubber hands' flat
    face as measured from the meshes (10–90 % area extents, to 1 mm)."""
    from locoman.common.robot.hands import flat_face
    from locoman.common.robot.loading import CONTACT_PATCHES, PALM_HALF_Z, PALM_X
    from locoman.common.scenario_files import load_scenario

    for hand in ("left_rubber_hand", "right_rubber_hand"):
        face = flat_face(hand)
        assert face.x[0] - 1e-3 <= PALM_X[0] and PALM_X[1] <= face.x[1] + 1e-3, face
        assert face.z[0] - 1e-3 <= -PALM_HALF_Z and PALM_HALF_Z <= face.z[1] + 1e-3, face
        assert 0.003 < face.area < 0.005 and 0.0085 < abs(face.y) < 0.016
    for name in ("scenario1", "scenario2"):
        sc = load_scenario(name)
        for iface, frame in (("left_hand", "left_palm"), ("right_hand", "right_palm")):
            assert sc.interface(iface).patch == pytest.approx(CONTACT_PATCHES[frame])
