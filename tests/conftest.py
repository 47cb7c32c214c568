"""Session fixtures: real problem-(10) solves shared by the trajopt, validator and viewer tests."""

from __future__ import annotations

import os
import signal

import pytest


def pytest_configure(config):
    """Give the session a SIGINT handler when it was started with SIGINT ignored.

    A shell without job control starts background commands (``make test &``, nohup)
    with SIGINT ignored, and an ignored signal is inherited across exec: the
    coordinators and workers the end-to-end tests start would then ignore the SIGINT
    they are stopped with (20 s, then SIGKILL, 7 failures). A handled signal is reset to
    the default in a child, so Python there installs its KeyboardInterrupt as usual.
    """
    if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    # the suite solves problem (8) interpreted (deterministic, and no ~3 min background
    # gcc competing with the tests); tests/workers/test_kinematic_background.py covers
    # the compiled path
    os.environ.setdefault("LOCOMAN_KIN_COMPILE", "0")


@pytest.fixture(scope="session")
def lift_solution():
    """(scenario, TrajectoryResult) of scenario 1's two-handed lift-and-place, solved once."""
    from locoman.common.modes import Prefix
    from locoman.common.scenario_files import load_scenario
    from locoman.workers.trajopt import solve_sequence
    from tests.common.test_modes import LIFT

    sc = load_scenario("scenario1")
    return sc, solve_sequence(sc, Prefix.parse(";".join(LIFT), sc))


@pytest.fixture(scope="session")
def throw_solution():
    """(scenario, TrajectoryResult) of scenario 2's two-handed throw, solved once."""
    from locoman.common.modes import Prefix
    from locoman.common.scenario_files import load_scenario
    from locoman.workers.trajopt import solve_sequence
    from tests.workers.test_trajopt import THROW

    sc = load_scenario("scenario2")
    return sc, solve_sequence(sc, Prefix.parse(";".join(THROW), sc))


@pytest.fixture(scope="session")
def step_down_solution():
    """(scenario, TrajectoryResult) of scenario 2's throw with the left foot lifted in
    flight and put down as the box lands (c_K), solved once."""
    from locoman.common.modes import Prefix
    from locoman.common.scenario_files import load_scenario
    from locoman.workers.trajopt import solve_sequence
    from tests.workers.test_trajopt import STEP_DOWN

    sc = load_scenario("scenario2")
    return sc, solve_sequence(sc, Prefix.parse(";".join(STEP_DOWN), sc))


@pytest.fixture(scope="session")
def lift_file(lift_solution, tmp_path_factory):
    """The lift's trajectory as an .npz file (a real solve; converged or not)."""
    _, result = lift_solution
    assert result.trajectory is not None, (result.status, result.failures)
    path = tmp_path_factory.mktemp("lift") / "lift.npz"
    result.trajectory.save(path)
    return path
