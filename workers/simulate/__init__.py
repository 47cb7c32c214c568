"""Rollouts of planned trajectories in MuJoCo: model, controller, verdict (docs/simulation.md).

``simulate(traj, settle=1.0)`` returns a ``Simulation`` (verdict, simulated trajectory,
wall time). MuJoCo is imported lazily, so importing this package costs nothing.
"""

from __future__ import annotations

from locoman.workers.simulate.rollout import SETTLE_S, Simulation, simulate

__all__ = ["SETTLE_S", "Simulation", "simulate"]
