"""The store's blob and JSON columns: configurations, trajectories, lists and maps.

``nodes.configurations`` holds the (q, object pose) pairs of problem (8) and
``solutions.trajectory`` the trajectory file contract's arrays, both msgpack with the
wire's numpy encoding (``common.wire``). The ``*_json`` helpers serve the text columns
(``durations``, ``residuals``, ``failures``, ``timings``). ``result_cache.result`` holds a
whole solver result (``KinematicResult``/``TrajectoryResult``) as the msgpack of its wire
map, the very encoding of a ``KinResult``/``ToResult`` body. A bad blob raises
``DecodeError``.
"""

from __future__ import annotations

import json
from typing import Any

import msgpack
import numpy as np

from locoman.common import wire
from locoman.common.errors import DecodeError
from locoman.common.results import Configurations
from locoman.common.trajectory import Trajectory


def encode_configurations(configurations: Configurations) -> bytes:
    """Configurations -> msgpack bytes (the ``nodes.configurations`` column)."""
    return msgpack.packb(wire.to_wire(list(configurations)), use_bin_type=True)


def decode_configurations(blob: bytes) -> Configurations:
    """Inverse of ``encode_configurations``; ``DecodeError`` on a bad blob."""
    return wire.check_configs(_unpack(blob, "configurations"), "configurations")


def encode_arrays(arrays: dict[str, np.ndarray]) -> bytes:
    """A name -> array map -> msgpack bytes."""
    return msgpack.packb(wire.to_wire(dict(arrays)), use_bin_type=True)


def decode_arrays(blob: bytes) -> dict[str, np.ndarray]:
    """Inverse of ``encode_arrays``; ``DecodeError`` on a bad blob."""
    return wire.check_arrays(_unpack(blob, "arrays"), "trajectory")


def encode_trajectory(trajectory: Trajectory) -> bytes:
    """A trajectory -> the ``solutions.trajectory`` blob (its file-contract arrays)."""
    return encode_arrays(trajectory.to_arrays())


def decode_trajectory(blob: bytes) -> Trajectory:
    """Inverse of ``encode_trajectory``; ``DecodeError`` or ``TrajectoryError`` on a bad blob."""
    return Trajectory.from_arrays(decode_arrays(blob))


def encode_result(result: Any) -> bytes:
    """A solver result -> msgpack bytes of its wire fields (the ``result_cache.result`` column)."""
    return msgpack.packb(wire.body_to_wire(result), use_bin_type=True)


def decode_result(cls: type, blob: bytes) -> Any:
    """Inverse of ``encode_result`` for the result type ``cls``; ``DecodeError`` on a bad blob
    (every field checked as on the wire)."""
    return wire.body_from_wire(cls, _unpack(blob, "result"), cls.__name__)


def to_json(value: Any) -> str:
    """A list or map column value -> its JSON text (tuples as lists)."""
    return json.dumps(value if isinstance(value, dict) else list(value))


def _unpack(blob: bytes, what: str) -> Any:
    try:
        return msgpack.unpackb(bytes(blob), raw=False)
    except Exception as exc:
        raise DecodeError(f"{what} blob: {exc or type(exc).__name__}") from None
