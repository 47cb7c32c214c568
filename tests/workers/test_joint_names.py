"""The trajectory file's ``joint_names``: recorded in pinocchio order, checked by the
validator, optional on reading (files written before the field still load)."""

from __future__ import annotations

import numpy as np
import pytest

from locoman.common.errors import TrajectoryError
from locoman.common.robot import load_robot
from locoman.common.scenario_files import load_scenario
from locoman.common.trajectory import Trajectory
from locoman.workers.validate import validate
from tests.workers.test_validate import resting


@pytest.fixture(scope="module")
def legacy():
    """A valid trajectory (box resting on the table) without joint_names."""
    sc = load_scenario("scenario1")
    return resting(sc, (0.75, 0.0, sc.table.top + 0.125))


def test_model_order_validates(legacy):
    """Joint names recorded in the model's order pass the structure check."""
    names = load_robot().joint_names
    traj = legacy.replace(joint_names=names)
    report = validate(traj)
    assert report.valid, report.failures
    assert traj.joint_names == names and len(names) == traj.q.shape[1] - 7


def test_swapped_names_fail_structure(legacy):
    """Two joints swapped in joint_names fail ``structure`` naming the field."""
    names = list(load_robot().joint_names)
    names[0], names[1] = names[1], names[0]
    report = validate(legacy.replace(joint_names=tuple(names)))
    assert not report.valid
    assert any(f.startswith("structure") and "joint_names" in f for f in report.failures)


def test_wrong_count_rejected_on_load(legacy):
    """A joint_names list whose length is not nq − 7 is a TrajectoryError naming the field."""
    with pytest.raises(TrajectoryError, match="joint_names"):
        legacy.replace(joint_names=("a", "b"))


def test_old_file_without_names_loads_and_validates(legacy, tmp_path):
    """A file without the joint_names key loads with () and still validates."""
    arrays = legacy.replace(joint_names=load_robot().joint_names).to_arrays()
    del arrays["joint_names"]
    path = tmp_path / "old.npz"
    np.savez(path, **arrays)
    back = Trajectory.load(path)
    assert back.joint_names == ()
    assert validate(back).valid


def test_names_survive_the_file(legacy, tmp_path):
    """joint_names are written as a unicode array and read back unchanged."""
    names = load_robot().joint_names
    path = tmp_path / "new.npz"
    legacy.replace(joint_names=names).save(path)
    with np.load(path, allow_pickle=False) as npz:
        assert npz["joint_names"].dtype.kind == "U"
    assert Trajectory.load(path).joint_names == names
