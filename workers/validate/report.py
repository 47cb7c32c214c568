"""Tolerances of every validator check and the ``ValidationReport`` it returns.

Each check reports its *worst residual*: a violation ≥ 0 (0 = exact) that fails
above its tolerance, except ``collision``, which reports the minimum signed
distance [m] and fails below −tolerance. ``docs/trajectory.md`` explains each one.
Force tolerances scale with the robot's weight M g (≈ 327 N for the G1); the
object's with the box weight m g.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from locoman.common.end_state import DRIFT, DRIFT_LEVER, REST_SPEED

#: Tolerance of a reported figure that never fails (JSON null).
INFORMATIVE = float("inf")
#: Check name → (tolerance, unit). Scales ``Mg`` / ``mg`` are filled in per trajectory.
TOLERANCES: dict[str, tuple[float, str]] = {
    "structure": (0.0, "-"),  # model/scenario agreement (nq, nv, interfaces, modes, T_k)
    "finite": (0.0, "-"),
    "quaternion_norm": (1e-6, "1"),  # | |quat| − 1 |, robot base and box
    "durations": (1e-9, "s"),  # |Σ_{i ∈ k} dt_i − T_k|
    "integration_q": (1e-6, "m, rad"),  # q_{i+1} vs pin.integrate(q_i, dt_i v_{i+1})
    "integration_object": (1e-6, "m, 1"),  # pose_{i+1} vs pose_i · exp6(dt_i ν_{i+1})
    "centroidal_momentum": (1e-6, "Mg·s"),  # h_i vs A_G(q_i) v_i, relative to M·(1 m/s)
    "momentum_rate": (INFORMATIVE, "Mg"),  # ḣ(q_i, v_i, a_i) − (Σf + Mg; Σ(p−c)×f + τ)
    "integrated_momentum": (DRIFT, "Mg"),  # (h_{i+1} − h_i)/dt_i − (Σf + Mg), linear
    "integrated_angular_momentum": (DRIFT * DRIFT_LEVER, "Mg·m"),  # the same, angular
    "torque_limit": (1e-6, "relative"),  # max(|τ_j| / effort_j) − 1, base rows balanced
    "object_newton_euler": (INFORMATIVE, "mg"),  # box Newton–Euler at a_i, body frame
    "object_integrated_momentum": (DRIFT, "mg"),  # box Δ(m ṗ)/dt − (Σf + mg), world
    "object_integrated_angular_momentum": (DRIFT * DRIFT_LEVER, "mg·m"),  # box Δ(R I ω)/dt − Σ τ
    "joint_position": (1e-6, "rad"),
    "joint_velocity": (1e-6, "rad/s"),
    "contact_point": (1e-4, "m"),  # stored point vs the interface frame origin
    "sticking_position": (1e-4, "m"),  # drift of the frame relative to the partner
    "sticking_rotation": (1e-3, "rad"),
    "contact_surface": (1e-4, "m"),  # |normal offset| of the frame from the partner plane
    "contact_normal": (1e-3, "rad"),  # angle between the frame's z and −(partner z)
    "contact_patch": (1e-4, "m"),  # frame origin outside the partner's patch
    "free_wrench": (1e-3, "Mg"),  # |w| of a free interface
    "normal_force": (1e-3, "Mg"),  # −f_n (unilateral)
    "friction_cone": (1e-3, "Mg"),  # |f_t| − μ f_n
    "sliding_friction": (1e-3, "Mg"),  # slide: |f_t + μ f_n v_t/√(|v_t|² + ε²)| (common.sliding)
    "center_of_pressure": (1e-4, "m"),  # CoP outside the own patch (soles, palms, box bottom)
    "torsion": (1e-4, "m"),  # (|τ_n| − TORSION μ min(patch) f_n) / f_n
    "collision": (1e-4, "m"),  # minimum signed distance; fails below −tolerance
    "goal_mode": (0.0, "-"),  # c_K puts the goal interface on the goal partner
    "goal_support": (0.0, "-"),  # c_K has one of goal.support in contact (on its feet)
    "goal_surface": (1e-4, "m"),  # |height of box bottom above the tabletop|
    "goal_upright": (1e-3, "rad"),
    "goal_region": (1e-4, "m"),  # box centre outside goal.region_x/region_y
    "goal_velocity": (1e-4, "m/s"),  # upward velocity of the box at the last knot
    "goal_stopping": (1e-4, "m"),  # v²/(2 μ g) − distance left to the far edge
    "goal_spin": (1e-4, "rad/s"),  # landed: |ω| − LANDING_SPIN at the last knot
    "goal_rest": (REST_SPEED, "m/s, rad/s"),  # placed: |box twist| at the last knot
    "robot_rest": (REST_SPEED, "m/s, rad/s"),  # robot_at_rest: |v| at the last knot
    "hold": (0.0, "-"),  # the file records the hold of c_K at the last knot
    "hold_rnea_base": (1e-3, "Mg"),  # floating-base rows of rnea(q_N, v_N, 0) − Σ Jᵀ w_hold
    "hold_torque_limit": (1e-6, "relative"),  # the hold's max(|τ_j| / effort_j) − 1
    "hold_object": (1e-3, "mg"),  # placed box: Σf + mg, Σ moments under c_K's wrenches
}
#: Checks whose residual is a minimum distance (fails below −tolerance).
MINIMUM_CHECKS = ("collision",)


def tolerances(robot_weight: float, object_weight: float) -> dict[str, float]:
    """Absolute tolerances for a robot of weight Mg [N] and a box of weight mg [N]."""
    scale = {
        "Mg": robot_weight,
        "mg": object_weight,
        "Mg·s": robot_weight / 9.81,
        "Mg·m": robot_weight,
        "mg·m": object_weight,
    }
    return {k: tol * scale.get(unit, 1.0) for k, (tol, unit) in TOLERANCES.items()}


@dataclass(frozen=True)
class ValidationReport:
    """Verdict of ``validate``: worst residual and tolerance per check, one line per failure."""

    valid: bool
    residuals: dict[str, float]
    tolerances: dict[str, float]
    failures: list[str] = field(default_factory=list)

    @property
    def failed_checks(self) -> tuple[str, ...]:
        """Names of the checks that failed (``failures`` lines start with them)."""
        return tuple(line.split(":", 1)[0] for line in self.failures)

    def to_dict(self) -> dict:
        """JSON-ready form (what ``locoman validate --json`` prints)."""
        return {
            "valid": self.valid,
            "residuals": dict(self.residuals),
            # an informative check (tolerance inf) has none: JSON null
            "tolerances": {
                k: (None if v == float("inf") else v) for k, v in self.tolerances.items()
            },
            "failures": list(self.failures),
        }


class Recorder:
    """Collects the worst residual of each check and where it occurred."""

    def __init__(self, tol: dict[str, float]):
        self.tol = tol
        self.worst: dict[str, float] = {}
        self.where: dict[str, str] = {}

    def add(self, check: str, value: float, where: str = "") -> None:
        """Record one residual (a violation, or a distance for ``MINIMUM_CHECKS``)."""
        value = float(value)
        lower = check in MINIMUM_CHECKS
        old = self.worst.get(check)
        if old is None or (value < old if lower else value > old) or value != value:
            self.worst[check] = value
            self.where[check] = where

    def touch(self, check: str) -> None:
        """Mark a check as run with nothing to measure (residual 0)."""
        self.worst.setdefault(check, 0.0)
        self.where.setdefault(check, "")

    def fail(self, check: str, message: str) -> None:
        """A check that fails outright (structure, mode): residual 1."""
        self.worst[check] = 1.0
        self.where[check] = message

    def report(self) -> ValidationReport:
        failures = []
        for check, value in self.worst.items():
            tol = self.tol[check]
            bad = value != value or (value < -tol if check in MINIMUM_CHECKS else value > tol)
            if bad:
                at = f" at {self.where[check]}" if self.where[check] else ""
                failures.append(f"{check}: {value:.4g} (tolerance {tol:.3g}){at}")
        tols = {k: self.tol[k] for k in self.worst}
        return ValidationReport(not failures, dict(self.worst), tols, failures)
