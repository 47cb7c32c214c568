"""Session fixtures shared across test packages: one real solve of scenario 1's lift."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def lift_solved():
    """(scenario, TrajectoryResult) of scenario 1's two-handed lift-and-place, solved once."""
    from common.modes import Prefix
    from common.scenario import load_scenario
    from tests.common.test_modes import LIFT
    from workers.trajopt import solve_sequence

    sc = load_scenario("scenario1")
    return sc, solve_sequence(sc, Prefix.parse(";".join(LIFT), sc))


@pytest.fixture(scope="session")
def lift_file(lift_solved, tmp_path_factory):
    """The lift's trajectory as an .npz file (a real solve; converged or not)."""
    _, result = lift_solved
    assert result.trajectory is not None, (result.status, result.failures)
    path = tmp_path_factory.mktemp("lift") / "lift.npz"
    result.trajectory.save(path)
    return path
