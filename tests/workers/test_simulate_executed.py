"""A recorded plan that executes: the one-hand push of the wide box on the low table.

The search (``locoman run wide_push``, seed 0) validated it; the file is that solution,
exported. It must still pass the validator and, rolled out in MuJoCo with the tracking
controller, meet every criterion of the verdict.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from locoman.common.trajectory import Trajectory
from locoman.workers.simulate import simulate
from locoman.workers.validate import validate

PLAN = Path(__file__).resolve().parents[1] / "data" / "wide_push_executed.npz"


def test_the_recorded_wide_push_is_valid_and_executes():
    """The recorded push validates and executes: box upright at rest in X_goal, robot on
    its soles, no link on floor or table, no motor saturated past its bound."""
    plan = Trajectory.load(PLAN)
    report = validate(plan)
    assert report.valid, report.failures
    sim = simulate(plan)
    assert sim.verdict.executed, (sim.verdict.first_failure, sim.verdict.held)
    assert all(sim.verdict.held.values()) and sim.verdict.first_failure is None


def test_the_push_without_its_palm_force_is_refused():
    """The same plan with the palm's push zeroed in the slide stage is refused by the
    validator: the box's momentum no longer integrates."""
    plan = Trajectory.load(PLAN)
    k = plan.interfaces.index("right_hand")
    w = np.array(plan.wrenches)
    w[plan.mode_index == 1, k] = 0.0
    bad = plan.replace(wrenches=w)
    assert "object_integrated_momentum" in validate(bad).failed_checks
