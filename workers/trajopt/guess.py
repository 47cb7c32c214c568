"""Warm start of problem (10) from a solved trajectory of a *sibling* sequence.

Siblings share c_0..c_{K-1} and differ only in the goal mode c_K (which foot the robot
ends on, whether a lifted foot comes down as the box lands). Problem (8) gives each of
them its own configurations, and the interpolated warm start (``warmstart``) of one
sibling may stall where another converged. On the 2026-12-22 scenario-2 runs, four
stalled throws were solved in 8–14 s each from a validated sibling's trajectory. From
their own configurations the same four took 22–60 s, and one of them still stalled.

``from_trajectory`` turns the file's arrays into a ``WarmStart``:

* references and initial values: q, box pose, v, h and box twist per knot;
* accelerations: the finite differences that satisfy eq. (10)'s semi-implicit Euler
  rule exactly;
* durations T_k [s];
* wrenches [N, N·m]: the sibling's, zeroed on the interfaces this sequence leaves free
  and rebalanced per knot (``warmstart.balance``) against this sequence's contacts.

The posture pull of problem (10) then points at the sibling's motion, not at the
interpolation.
"""

from __future__ import annotations

import numpy as np

from locoman.common.errors import TrajectoryError
from locoman.common.modes import Prefix
from locoman.common.scenario import Scenario
from locoman.common.trajectory import Trajectory
from locoman.workers.trajopt.warmstart import WarmStart, balance


def check_guess(traj: Trajectory, scenario: Scenario, prefix: Prefix, knots: int) -> None:
    """A guess must have this sequence's stages, knots and interfaces (its joints are
    checked against the robot in ``from_trajectory``)."""
    K = prefix.depth
    if traj.n_stages != K or traj.n_intervals != K * knots:
        raise TrajectoryError(
            f"the guess has {traj.n_stages} stages and {traj.n_intervals} intervals; this "
            f"sequence needs {K} stages of {knots} knots ({K * knots} intervals)"
        )
    if tuple(traj.interfaces) != tuple(scenario.active):
        raise TrajectoryError(
            f"the guess's interfaces {list(traj.interfaces)} are not the scenario's "
            f"{list(scenario.active)}"
        )


def from_trajectory(
    scenario: Scenario, prefix: Prefix, traj: Trajectory, robot, knots: int
) -> WarmStart:
    """The warm start of ``prefix`` from ``traj`` (module doc); units as the file's."""
    check_guess(traj, scenario, prefix, knots)
    model = robot.model
    if traj.q.shape[1] != model.nq:
        raise TrajectoryError(f"the guess has nq = {traj.q.shape[1]}; the robot {model.nq}")
    data = model.createData()
    dt = traj.dt
    v, tw = np.array(traj.v), np.array(traj.object_twist)
    a = np.diff(v, axis=0) / dt[:, None]
    acc = np.diff(tw, axis=0) / dt[:, None]
    W = np.array(traj.wrenches)
    for i in range(traj.n_intervals):
        mode = prefix.modes[i // knots]
        for c, name in enumerate(scenario.active):
            if mode[name].free:
                W[i, c] = 0.0
        W[i] = balance(
            scenario, robot, data, mode, traj.q[i], v[i], a[i], traj.object_pose[i], tw[i],
            acc[i], W[i],
        )  # fmt: skip
    return WarmStart(
        qref=np.array(traj.q),
        oref=np.array(traj.object_pose),
        v=v,
        h=np.array(traj.h),
        twist=tw,
        a=a,
        acc=acc,
        wrenches=W,
        durations=np.array(traj.durations),
    )
