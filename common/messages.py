"""Versioned wire messages of the job queue (DESIGN.md "Contracts"), msgpack, no pickle.

Every message is a frozen dataclass with ``encode() -> bytes`` and a module-level
``decode(bytes)`` that returns the right class. On the wire a message is a msgpack
map with ``v`` (schema version), ``type`` and its fields; a numpy array is a map
``{"__nd__": 1, "dtype": str, "shape": [...], "data": bytes}`` (numeric, bool and
fixed-width string dtypes only). Anything else raises ``DecodeError`` naming the
message type and the field.

Flow (one iteration, DESIGN.md): a worker sends ``Ready`` (a pull credit), the
coordinator answers with a ``Job`` on that worker's own key, the worker replies with
``KinResult`` (problem 8), ``ToResult`` (problem 10) or ``JobFailed``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import msgpack
import numpy as np

from common.errors import DecodeError

VERSION = 1
_ARRAY_KINDS = "?biufcUS"

Configurations = tuple[tuple[np.ndarray, np.ndarray], ...]
"""[(q_i (nq,), object_pose_i (7,)), ...] of problem (8), one pair per mode, q_0 first."""


# ---------------------------------------------------------------- field checkers
def _array_to_wire(a: np.ndarray) -> dict:
    a = np.asarray(a)
    a = np.ascontiguousarray(a).reshape(a.shape)  # ascontiguousarray makes 0-d arrays 1-d
    if a.dtype.kind not in _ARRAY_KINDS:
        raise TypeError(f"array dtype {a.dtype} cannot go on the wire")
    return {"__nd__": 1, "dtype": a.dtype.str, "shape": list(a.shape), "data": a.tobytes()}


def _array_from_wire(obj: Any, where: str) -> np.ndarray:
    if not isinstance(obj, dict) or obj.get("__nd__") != 1:
        raise DecodeError(f"{where}: expected an encoded numpy array")
    try:
        dtype = np.dtype(obj["dtype"])
        shape = tuple(int(n) for n in obj["shape"])
        data = obj["data"]
    except (KeyError, TypeError, ValueError) as exc:
        raise DecodeError(f"{where}: bad array header ({exc})") from None
    if dtype.kind not in _ARRAY_KINDS or not isinstance(data, bytes):
        raise DecodeError(f"{where}: array dtype {dtype} not allowed on the wire")
    if any(n < 0 for n in shape) or math.prod(shape) * dtype.itemsize != len(data):
        raise DecodeError(f"{where}: array data of {len(data)} bytes does not fit {shape}")
    return np.frombuffer(data, dtype=dtype).reshape(shape).copy()


def _str(v: Any, where: str) -> str:
    if not isinstance(v, str):
        raise DecodeError(f"{where}: expected a string, got {type(v).__name__}")
    return v


def _int(v: Any, where: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise DecodeError(f"{where}: expected an integer, got {type(v).__name__}")
    return v


def _float(v: Any, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise DecodeError(f"{where}: expected a number, got {type(v).__name__}")
    return float(v)


def _bool(v: Any, where: str) -> bool:
    if not isinstance(v, bool):
        raise DecodeError(f"{where}: expected true/false, got {type(v).__name__}")
    return v


def _optional(check: Callable[[Any, str], Any]) -> Callable[[Any, str], Any]:
    def inner(v: Any, where: str) -> Any:
        return None if v is None else check(v, where)

    return inner


def _floats(v: Any, where: str) -> tuple[float, ...]:
    if not isinstance(v, list | tuple):
        raise DecodeError(f"{where}: expected a list of numbers")
    return tuple(_float(x, f"{where}[{i}]") for i, x in enumerate(v))


def _str_floats(v: Any, where: str) -> dict[str, float]:
    if not isinstance(v, dict):
        raise DecodeError(f"{where}: expected a map of name -> number")
    return {_str(k, where): _float(x, f"{where}.{k}") for k, x in v.items()}


def _configs(v: Any, where: str) -> Configurations:
    if not isinstance(v, list | tuple):
        raise DecodeError(f"{where}: expected a list of [q, object_pose] pairs")
    out = []
    for i, pair in enumerate(v):
        if not isinstance(pair, list | tuple) or len(pair) != 2:
            raise DecodeError(f"{where}[{i}]: expected a [q, object_pose] pair")
        out.append(
            (
                _array_from_wire(pair[0], f"{where}[{i}].q"),
                _array_from_wire(pair[1], f"{where}[{i}].object_pose"),
            )
        )
    return tuple(out)


def _arrays(v: Any, where: str) -> dict[str, np.ndarray]:
    if not isinstance(v, dict):
        raise DecodeError(f"{where}: expected a map of name -> array")
    return {_str(k, where): _array_from_wire(a, f"{where}.{k}") for k, a in v.items()}


def _kind(v: Any, where: str) -> str:
    if v not in ("kin", "to", "any"):
        raise DecodeError(f"{where}: expected 'kin', 'to' or 'any', got {v!r}")
    return v


def _to_wire(v: Any) -> Any:
    if isinstance(v, np.ndarray):
        return _array_to_wire(v)
    if isinstance(v, dict):
        return {k: _to_wire(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_to_wire(x) for x in v]
    if isinstance(v, np.generic):
        return v.item()
    return v


def _equal(a: Any, b: Any) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return (
            isinstance(a, np.ndarray)
            and isinstance(b, np.ndarray)
            and a.dtype == b.dtype
            and a.shape == b.shape
            and bool(np.array_equal(a, b, equal_nan=a.dtype.kind in "fc"))
        )
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_equal(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


# ---------------------------------------------------------------- the messages
_REGISTRY: dict[str, type[Message]] = {}


@dataclass(frozen=True, eq=False)
class Message:
    """Base: field checkers in ``FIELDS``, wire name in ``TYPE``, equality that knows numpy."""

    TYPE: ClassVar[str] = ""
    FIELDS: ClassVar[dict[str, Callable[[Any, str], Any]]] = {}

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if cls.TYPE:
            _REGISTRY[cls.TYPE] = cls

    def encode(self) -> bytes:
        body = {"v": VERSION, "type": self.TYPE}
        for f in dataclasses.fields(self):
            body[f.name] = _to_wire(getattr(self, f.name))
        return msgpack.packb(body, use_bin_type=True)

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return all(
            _equal(getattr(self, f.name), getattr(other, f.name)) for f in dataclasses.fields(self)
        )

    __hash__ = None  # type: ignore[assignment]

    @classmethod
    def from_wire(cls, body: dict) -> Message:
        names = {f.name for f in dataclasses.fields(cls)}
        missing = sorted(names - body.keys())
        extra = sorted(body.keys() - names - {"v", "type"})
        if missing or extra:
            raise DecodeError(f"{cls.TYPE}: missing fields {missing} / unknown fields {extra}")
        return cls(**{n: cls.FIELDS[n](body[n], f"{cls.TYPE}.{n}") for n in names})


@dataclass(frozen=True, eq=False)
class Ready(Message):
    """A pull credit: worker ``worker`` of ``kind`` is idle and takes one job on its own key."""

    TYPE: ClassVar[str] = "ready"
    FIELDS: ClassVar = {"worker": _str, "kind": _kind}
    worker: str
    kind: str


@dataclass(frozen=True, eq=False)
class Job(Message):
    """One solve: ``kind`` 'kin' = problem (8) for ``prefix`` warm-started from the parent's
    configurations; 'to' = problem (10) seeded with the prefix's kinematic configurations."""

    TYPE: ClassVar[str] = "job"
    FIELDS: ClassVar = {
        "job_id": _int,
        "run_id": _int,
        "kind": _kind,
        "attempt": _int,
        "scenario_name": _str,
        "scenario_text": _str,
        "prefix": _str,
        "configurations": _optional(_configs),
    }
    job_id: int
    run_id: int
    kind: str
    attempt: int
    scenario_name: str
    scenario_text: str
    prefix: str
    configurations: Configurations | None = None


@dataclass(frozen=True, eq=False)
class KinResult(Message):
    """Result of problem (8): feasibility, J_kin of eq. (14), one configuration per mode."""

    TYPE: ClassVar[str] = "kin_result"
    FIELDS: ClassVar = {
        "job_id": _int,
        "attempt": _int,
        "worker": _str,
        "feasible": _bool,
        "j_kin": _float,
        "configurations": _configs,
        "solve_time_s": _float,
        "iterations": _int,
        "status": _str,
        "max_violation": _float,
        "reason": _optional(_str),
    }
    job_id: int
    attempt: int
    worker: str
    feasible: bool
    j_kin: float
    configurations: Configurations
    solve_time_s: float
    iterations: int
    status: str
    max_violation: float
    reason: str | None = None


@dataclass(frozen=True, eq=False)
class ToResult(Message):
    """Result of problem (10): ``converged`` = solver succeeded and validator accepted;
    J_res, J_jerk of eq. (15); ``trajectory`` holds the .npz contract arrays or None."""

    TYPE: ClassVar[str] = "to_result"
    FIELDS: ClassVar = {
        "job_id": _int,
        "attempt": _int,
        "worker": _str,
        "converged": _bool,
        "valid": _bool,
        "j_res": _float,
        "j_jerk": _float,
        "durations": _floats,
        "trajectory": _optional(_arrays),
        "solve_time_s": _float,
        "iterations": _int,
        "status": _str,
        "residuals": _str_floats,
    }
    job_id: int
    attempt: int
    worker: str
    converged: bool
    valid: bool
    j_res: float
    j_jerk: float
    durations: tuple[float, ...]
    trajectory: dict[str, np.ndarray] | None
    solve_time_s: float
    iterations: int
    status: str
    residuals: dict[str, float]


@dataclass(frozen=True, eq=False)
class JobFailed(Message):
    """The handler raised (or returned garbage): ``error`` is the one-line reason."""

    TYPE: ClassVar[str] = "job_failed"
    FIELDS: ClassVar = {
        "job_id": _int,
        "attempt": _int,
        "worker": _str,
        "error": _str,
        "elapsed_s": _float,
    }
    job_id: int
    attempt: int
    worker: str
    error: str
    elapsed_s: float


Result = KinResult | ToResult | JobFailed


def decode(data: bytes) -> Message:
    """Bytes -> the message; ``DecodeError`` on bad msgpack, unknown type/version, bad field."""
    try:
        body = msgpack.unpackb(bytes(data), raw=False, strict_map_key=False)
    except Exception as exc:  # msgpack raises several unrelated types
        raise DecodeError(f"not a msgpack message: {type(exc).__name__}: {exc}") from None
    if not isinstance(body, dict):
        raise DecodeError(f"expected a msgpack map, got {type(body).__name__}")
    version, kind = body.get("v"), body.get("type")
    if version != VERSION:
        raise DecodeError(f"unsupported message version {version!r} (this build speaks {VERSION})")
    cls = _REGISTRY.get(kind) if isinstance(kind, str) else None
    if cls is None:
        raise DecodeError(f"unknown message type {kind!r}; valid: " + ", ".join(sorted(_REGISTRY)))
    return cls.from_wire(body)


# ---------------------------------------------------------------- blobs for the store
def encode_configurations(configurations: Configurations) -> bytes:
    """Configurations -> msgpack bytes (the ``nodes.configurations`` column)."""
    return msgpack.packb(_to_wire(list(configurations)), use_bin_type=True)


def decode_configurations(blob: bytes) -> Configurations:
    """Inverse of ``encode_configurations``; ``DecodeError`` on a bad blob."""
    try:
        body = msgpack.unpackb(bytes(blob), raw=False)
    except Exception as exc:
        raise DecodeError(f"configurations blob: {exc}") from None
    return _configs(body, "configurations")


def encode_arrays(arrays: dict[str, np.ndarray]) -> bytes:
    """A name -> array map -> msgpack bytes (the ``solutions.trajectory`` column)."""
    return msgpack.packb(_to_wire(dict(arrays)), use_bin_type=True)


def decode_arrays(blob: bytes) -> dict[str, np.ndarray]:
    """Inverse of ``encode_arrays``; ``DecodeError`` on a bad blob."""
    try:
        body = msgpack.unpackb(bytes(blob), raw=False)
    except Exception as exc:
        raise DecodeError(f"arrays blob: {exc}") from None
    return _arrays(body, "trajectory")
