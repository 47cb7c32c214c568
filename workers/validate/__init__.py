"""Independent numeric check of a trajectory (pinocchio + coal, no CasADi in this package).

``validate(traj, scenario=None) -> ValidationReport``; the checks, the discretisation
they assume and their tolerances are documented in ``docs/trajectory.md``.
"""

from locoman.workers.validate.checks import validate
from locoman.workers.validate.report import TOLERANCES, ValidationReport

__all__ = ["TOLERANCES", "ValidationReport", "validate"]
