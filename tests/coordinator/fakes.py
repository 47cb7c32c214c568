"""Fake solver results for the tree and recorder tests (no database, no store module)."""

from __future__ import annotations

import hashlib

import numpy as np

from locoman.common.results import KinematicResult, TrajectoryResult


def pseudo(prefix: str) -> tuple[bool, float]:
    """Deterministic fake of problem (8): (feasible, J_kin) from the prefix text."""
    h = int(hashlib.sha256(prefix.encode()).hexdigest()[:8], 16)
    return h % 4 != 0, 0.1 + (h % 800) / 1000


def fake_configs(prefix: str) -> tuple:
    return tuple((np.zeros(3), np.array([0, 0, 0, 0, 0, 0, 1.0])) for _ in prefix.split(";"))


def kin_result(prefix: str) -> KinematicResult:
    """The fake problem (8) result of ``prefix``."""
    feasible, j_kin = pseudo(prefix)
    return KinematicResult(feasible, j_kin, fake_configs(prefix), status="fake")


def to_result(w_jerk: float) -> TrajectoryResult:
    """A fake validated problem (10) result: J_res = 0.01, J_jerk = 10, J_TO set."""
    result = TrajectoryResult(True, True, 0.01, 10.0, [0.5], None, status="fake")
    return result.with_j_to(w_jerk)
