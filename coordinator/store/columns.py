"""Solver results <-> row columns: one column per wire field (``common.wire``).

A ``KinematicResult`` becomes ``nodes`` columns (``schema.KIN_COLUMN`` names the one
that differs), a ``TrajectoryResult`` ``solutions`` columns (the audit's verdict rows
take the same names), a ``SimulationResult`` ``simulations`` columns. Maps and lists
are JSON text, trajectories the codec's blobs.
"""

from __future__ import annotations

from typing import Any

from locoman.common import wire
from locoman.common.results import KinematicResult, SimulationResult, TrajectoryResult
from locoman.coordinator.store import codec
from locoman.coordinator.store.schema import KIN_COLUMN


def _column_value(value: Any) -> Any:
    if isinstance(value, dict | list | tuple):
        return codec.to_json(value)
    return value


def kin_columns(result: KinematicResult) -> dict[str, Any]:
    """The ``nodes`` columns of a kinematic result, one per field (JSON for maps)."""
    out = {}
    for name in wire.schema(KinematicResult):
        if name not in ("configurations", "j_kin"):  # kept only when feasible and finite
            out[KIN_COLUMN.get(name, name)] = _column_value(getattr(result, name))
    return out


def solution_columns(result: TrajectoryResult) -> dict[str, Any]:
    """The ``solutions`` columns of a trajectory result, one per wire field."""
    out = {}
    for name in wire.schema(TrajectoryResult):
        value = getattr(result, name)
        if name == "trajectory":
            out[name] = codec.encode_trajectory(value) if value is not None else None
        else:
            out[name] = _column_value(value)
    return out


def simulation_columns(result: SimulationResult) -> dict[str, Any]:
    """The ``simulations`` columns of a rollout, one per field (``executed`` apart, it is
    ``insert_simulation``'s; JSON for maps, NULL ``first_failure`` when executed)."""
    out = {}
    for name in wire.schema(SimulationResult):
        value = getattr(result, name)
        if name == "executed":
            continue
        if name == "trajectory":
            out[name] = codec.encode_trajectory(value) if value is not None else None
        elif name == "first_failure":
            out[name] = value or None
        else:
            out[name] = _column_value(value)
    return out
