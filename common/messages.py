"""Versioned wire messages of the job queue, msgpack, no pickle.

Every message is a frozen dataclass with ``encode() -> bytes`` and a module-level
``decode(bytes)`` that returns the right class. On the wire a message is a msgpack
map with ``v`` (schema version), ``type`` and its fields, each checked by a codec of
``common.wire`` (numpy arrays included). ``decode`` raises ``DecodeError`` and nothing
else, whatever the bytes: a process that reads the wire cannot be killed by a message.

Flow (one iteration): a worker sends ``Ready`` (a pull credit), the coordinator answers
with a ``Job`` on that worker's own key carrying an unguessable lease ``token``, the
worker replies with ``KinResult`` (problem 8), ``ToResult`` (problem 10) or
``JobFailed``, echoing job id, attempt, its worker id and the token; the coordinator
applies a result only when all four match the open lease.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import msgpack
import numpy as np

from common import wire
from common.errors import DecodeError

VERSION = 2
"""2: lease tokens on jobs and results, host/pid/bad_messages on ``Ready`` (issue 14)."""

Configurations = tuple[tuple[np.ndarray, np.ndarray], ...]
"""[(q_i (nq,), object_pose_i (7,)), ...] of problem (8), one pair per mode, q_0 first."""

_REGISTRY: dict[str, type[Message]] = {}
_host = wire.check_short_str(255)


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
            body[f.name] = wire.to_wire(getattr(self, f.name))
        return msgpack.packb(body, use_bin_type=True)

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return all(
            wire.equal(getattr(self, f.name), getattr(other, f.name))
            for f in dataclasses.fields(self)
        )

    __hash__ = None  # type: ignore[assignment]

    @classmethod
    def from_wire(cls, body: dict) -> Message:
        if not all(isinstance(k, str) for k in body):
            raise DecodeError(f"{cls.TYPE}: every field name must be a string")
        names = [f.name for f in dataclasses.fields(cls)]
        missing = sorted(set(names) - body.keys())
        extra = sorted(body.keys() - set(names) - {"v", "type"})
        if missing or extra:
            shown = [e[:40] for e in extra[:5]]
            raise DecodeError(f"{cls.TYPE}: missing fields {missing} / unknown fields {shown}")
        return cls(**{n: cls.FIELDS[n](body[n], f"{cls.TYPE}.{n}") for n in names})


@dataclass(frozen=True, eq=False)
class Ready(Message):
    """A pull credit: worker ``worker`` of ``kind`` is idle and takes one job on its own key.

    ``host`` and ``pid`` say where it runs (``locoman workers``); ``bad_messages`` is how
    many undecodable messages it has dropped so far."""

    TYPE: ClassVar[str] = "ready"
    FIELDS: ClassVar = {
        "worker": wire.check_name,
        "kind": wire.check_kind,
        "host": _host,
        "pid": wire.check_int,
        "bad_messages": wire.check_int,
    }
    worker: str
    kind: str
    host: str = ""
    pid: int = 0
    bad_messages: int = 0


@dataclass(frozen=True, eq=False)
class Job(Message):
    """One solve: ``kind`` 'kin' = problem (8) for ``prefix`` warm-started from the parent's
    configurations; 'to' = problem (10) seeded with the prefix's kinematic configurations.
    ``token`` is the lease's secret; the result must carry it back."""

    TYPE: ClassVar[str] = "job"
    FIELDS: ClassVar = {
        "job_id": wire.check_int,
        "run_id": wire.check_int,
        "kind": wire.check_kind,
        "attempt": wire.check_int,
        "scenario_name": wire.check_str,
        "scenario_text": wire.check_str,
        "prefix": wire.check_str,
        "configurations": wire.optional(wire.check_configs),
        "token": wire.check_token,
    }
    job_id: int
    run_id: int
    kind: str
    attempt: int
    scenario_name: str
    scenario_text: str
    prefix: str
    configurations: Configurations | None = None
    token: str = ""


@dataclass(frozen=True, eq=False)
class KinResult(Message):
    """Result of problem (8): feasibility, J_kin of eq. (14), one configuration per mode."""

    TYPE: ClassVar[str] = "kin_result"
    FIELDS: ClassVar = {
        "job_id": wire.check_int,
        "attempt": wire.check_int,
        "worker": wire.check_name,
        "feasible": wire.check_bool,
        "j_kin": wire.check_float,
        "configurations": wire.check_configs,
        "solve_time_s": wire.check_float,
        "iterations": wire.check_int,
        "status": wire.check_str,
        "max_violation": wire.check_float,
        "reason": wire.optional(wire.check_str),
        "token": wire.check_token,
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
    token: str = ""


@dataclass(frozen=True, eq=False)
class ToResult(Message):
    """Result of problem (10): ``converged`` = solver succeeded and validator accepted;
    J_res, J_jerk of eq. (15); ``trajectory`` holds the .npz contract arrays or None."""

    TYPE: ClassVar[str] = "to_result"
    FIELDS: ClassVar = {
        "job_id": wire.check_int,
        "attempt": wire.check_int,
        "worker": wire.check_name,
        "converged": wire.check_bool,
        "valid": wire.check_bool,
        "j_res": wire.check_float,
        "j_jerk": wire.check_float,
        "durations": wire.check_floats,
        "trajectory": wire.optional(wire.check_arrays),
        "solve_time_s": wire.check_float,
        "iterations": wire.check_int,
        "status": wire.check_str,
        "residuals": wire.check_str_floats,
        "token": wire.check_token,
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
    token: str = ""


@dataclass(frozen=True, eq=False)
class JobFailed(Message):
    """The handler raised (or returned garbage): ``error`` is the one-line reason."""

    TYPE: ClassVar[str] = "job_failed"
    FIELDS: ClassVar = {
        "job_id": wire.check_int,
        "attempt": wire.check_int,
        "worker": wire.check_name,
        "error": wire.check_str,
        "elapsed_s": wire.check_float,
        "token": wire.check_token,
    }
    job_id: int
    attempt: int
    worker: str
    error: str
    elapsed_s: float
    token: str = ""


Result = KinResult | ToResult | JobFailed
MESSAGE_TYPES: tuple[type[Message], ...] = (Ready, Job, KinResult, ToResult, JobFailed)


def decode(data: bytes) -> Message:
    """Bytes -> the message; ``DecodeError`` (and only that) for anything that is not one."""
    try:
        return _decode(data)
    except DecodeError:
        raise
    except Exception as exc:  # a checker bug must not kill the reader: still a bad message
        raise DecodeError(f"undecodable message ({type(exc).__name__})") from None


def _decode(data: bytes) -> Message:
    try:
        body = msgpack.unpackb(bytes(data), raw=False, strict_map_key=False)
    except Exception as exc:  # msgpack raises several unrelated types
        raise DecodeError(f"not a msgpack message: {type(exc).__name__}") from None
    if not isinstance(body, dict):
        raise DecodeError(f"expected a msgpack map, got {type(body).__name__}")
    version, kind = body.get("v"), body.get("type")
    if type(version) is not int or version != VERSION:
        shown = version if isinstance(version, int | str | None) else type(version).__name__
        raise DecodeError(f"unsupported message version {shown!r} (this build speaks {VERSION})")
    cls = _REGISTRY.get(kind) if isinstance(kind, str) else None
    if cls is None:
        shown = kind[:40] if isinstance(kind, str) else type(kind).__name__
        raise DecodeError(f"unknown message type {shown!r}; valid: " + ", ".join(sorted(_REGISTRY)))
    return cls.from_wire(body)


# ---------------------------------------------------------------- blobs for the store
def encode_configurations(configurations: Configurations) -> bytes:
    """Configurations -> msgpack bytes (the ``nodes.configurations`` column)."""
    return msgpack.packb(wire.to_wire(list(configurations)), use_bin_type=True)


def decode_configurations(blob: bytes) -> Configurations:
    """Inverse of ``encode_configurations``; ``DecodeError`` on a bad blob."""
    try:
        body = msgpack.unpackb(bytes(blob), raw=False)
    except Exception as exc:
        raise DecodeError(f"configurations blob: {exc}") from None
    return wire.check_configs(body, "configurations")


def encode_arrays(arrays: dict[str, np.ndarray]) -> bytes:
    """A name -> array map -> msgpack bytes (the ``solutions.trajectory`` column)."""
    return msgpack.packb(wire.to_wire(dict(arrays)), use_bin_type=True)


def decode_arrays(blob: bytes) -> dict[str, np.ndarray]:
    """Inverse of ``encode_arrays``; ``DecodeError`` on a bad blob."""
    try:
        body = msgpack.unpackb(bytes(blob), raw=False)
    except Exception as exc:
        raise DecodeError(f"arrays blob: {exc}") from None
    return wire.check_arrays(body, "trajectory")
