"""The trajectory file contract (common/trajectory.py): fields, shapes, file and wire round trips."""

from __future__ import annotations

import numpy as np
import pytest

from locoman.common.errors import TrajectoryError
from locoman.common.modes import initial_mode
from locoman.common.scenario_files import load_scenario
from locoman.common.trajectory import FIELDS, Trajectory, load
from locoman.coordinator.store.codec import decode_arrays, encode_arrays


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("scenario1")


def make(scenario, n=6, k=2, seed=0) -> Trajectory:
    """A random trajectory with contract shapes (not physical)."""
    rng = np.random.default_rng(seed)
    ni = len(scenario.active)
    mode = initial_mode(scenario).format()
    return Trajectory(
        t=np.cumsum(np.r_[0.0, rng.uniform(0.05, 0.1, n)]),
        q=rng.normal(size=(n + 1, 36)),
        v=rng.normal(size=(n + 1, 35)),
        h=rng.normal(size=(n + 1, 6)),
        object_pose=rng.normal(size=(n + 1, 7)),
        object_twist=rng.normal(size=(n + 1, 6)),
        wrenches=rng.normal(size=(n, ni, 6)),
        contact_points=rng.normal(size=(n, ni, 3)),
        interfaces=scenario.active,
        mode_index=np.repeat(np.arange(k), n // k),
        modes=(mode,) * (k + 1),
        durations=np.ones(k),
        scenario=scenario.text,
    )


def test_file_round_trip(tmp_path, scenario):
    """save then load gives an equal trajectory with the contract's keys and no pickled objects."""
    traj = make(scenario)
    path = tmp_path / "t.npz"
    traj.save(path)
    back = load(path)
    assert back == traj
    with np.load(path, allow_pickle=False) as npz:
        assert set(npz.files) == set(FIELDS)
        assert npz["interfaces"].dtype.kind == "U" and npz["scenario"].shape == ()


def test_wire_round_trip(scenario):
    """to_arrays / from_arrays survive the msgpack array codec unchanged."""
    traj = make(scenario)
    assert Trajectory.from_arrays(decode_arrays(encode_arrays(traj.to_arrays()))) == traj


def test_arrays_are_read_only(scenario):
    """Fields are frozen: arrays cannot be written in place."""
    traj = make(scenario)
    with pytest.raises(ValueError):
        traj.q[0, 0] = 1.0


def test_missing_file_raises(tmp_path):
    """A missing file raises TrajectoryError naming it."""
    with pytest.raises(TrajectoryError, match="no such trajectory file"):
        Trajectory.load(tmp_path / "nope.npz")


def test_corrupt_file_raises(tmp_path):
    """Bytes that are not an .npz archive raise TrajectoryError."""
    path = tmp_path / "junk.npz"
    path.write_bytes(b"garbage" * 10)
    with pytest.raises(TrajectoryError, match="junk.npz"):
        Trajectory.load(path)


def test_pickled_objects_rejected(tmp_path, scenario):
    """An object array (needs pickle) is refused on load."""
    arrays = make(scenario).to_arrays()
    arrays["modes"] = np.array(list(arrays["modes"]), dtype=object)
    path = tmp_path / "obj.npz"
    np.savez(path, **arrays)
    with pytest.raises(TrajectoryError):
        Trajectory.load(path)


def test_missing_field_named(tmp_path, scenario):
    """A file without ``durations`` raises a message naming the field."""
    arrays = make(scenario).to_arrays()
    del arrays["durations"]
    path = tmp_path / "short.npz"
    np.savez(path, **arrays)
    with pytest.raises(TrajectoryError, match="durations"):
        Trajectory.load(path)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("q", np.zeros((7, 20))),  # v then mismatches nq − 1
        ("h", np.zeros((7, 5))),
        ("wrenches", np.zeros((6, 4, 6))),
        ("mode_index", np.array([0, 0, 0, 2, 2, 2])),
        ("t", np.zeros(7)),
        ("modes", ("a", "b")),
    ],
)
def test_bad_shapes_name_the_field(scenario, field, value):
    """Off-contract shapes or values raise TrajectoryError naming the offending field."""
    expect = "'v'" if field == "q" else field
    with pytest.raises(TrajectoryError, match=expect):
        make(scenario).replace(**{field: value})


def test_stage_helpers(scenario):
    """stage_of maps intervals to stages (knot N to c_K); stage_knots includes the end knot."""
    traj = make(scenario, n=6, k=2)
    assert [traj.stage_of(i) for i in range(7)] == [0, 0, 0, 1, 1, 1, 2]
    assert list(traj.stage_knots(0)) == [0, 1, 2, 3]
    assert list(traj.stage_knots(1)) == [3, 4, 5, 6]
    assert traj.scenario_obj().name == "scenario1"
    assert np.allclose(traj.dt, np.diff(traj.t))
