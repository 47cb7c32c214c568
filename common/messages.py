"""Versioned wire messages of the job queue, msgpack, no pickle.

Every message is a frozen dataclass with ``encode() -> bytes`` and a module-level
``decode(bytes)`` that returns the right class. On the wire a message is a msgpack
map with ``v`` (schema version), ``type`` and its fields; each field's checker comes
from its declaration (``common.wire.schema``), numpy arrays included. ``decode`` raises
``DecodeError`` and nothing else, whatever the bytes: a process that reads the wire
cannot be killed by a message.

Flow (one iteration): a worker sends ``Ready`` (a pull credit), the coordinator answers
with a ``Job`` on that worker's own key carrying an unguessable lease ``token``, the
worker replies with ``KinResult`` (problem 8), ``ToResult`` (problem 10), ``SimResult``
(a ``sim`` job: the job's ``plan`` rolled out in MuJoCo) or ``JobFailed``, echoing job
id, attempt, its worker id and the token; the coordinator applies a result only when
all four match the open lease. A result's ``result`` is the solver's own result
dataclass (``common.results``).

A job names its scenario by ``scenario_digest`` (SHA-256 of the TOML text); the text
itself travels only in the first job a worker gets for that digest. A worker that does
not hold a digest answers ``JobFailed`` with an error starting ``MISSING_SCENARIO``,
and the coordinator sends the text with the retry.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import msgpack

from locoman.common import wire
from locoman.common.errors import DecodeError
from locoman.common.results import (
    Configurations,
    KinematicResult,
    SimulationResult,
    TrajectoryResult,
    check_trajectory,
)
from locoman.common.trajectory import Trajectory

VERSION = 5
"""3: results carry the solver's result dataclass, jobs a scenario digest;
4: a TO job may carry a ``guess`` trajectory (a retry seeded with a sibling's solution);
5: the job kind ``sim`` (a validated solution rolled out in MuJoCo): its ``Job`` carries
the ``plan`` trajectory, the worker answers ``SimResult`` (a ``SimulationResult``); a
job's ``kind`` is a job kind ('kin', 'to', 'sim'), no longer a worker kind."""

MISSING_SCENARIO = "MissingScenario"
"""How the error of a ``JobFailed`` starts when the worker lacked the job's scenario."""

_REGISTRY: dict[str, type[Message]] = {}
_host = wire.check_short_str(255)
_digest = wire.check_short_str(64)


@dataclass(frozen=True, eq=False)
class Message:
    """Base: wire name in ``TYPE``, fields (and their checkers) in the dataclass."""

    TYPE: ClassVar[str] = ""

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if cls.TYPE:
            _REGISTRY[cls.TYPE] = cls

    def encode(self) -> bytes:
        body = {"v": VERSION, "type": self.TYPE, **wire.body_to_wire(self)}
        return msgpack.packb(body, use_bin_type=True)

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return all(wire.equal(getattr(self, n), getattr(other, n)) for n in wire.schema(type(self)))

    __hash__ = None  # type: ignore[assignment]

    @classmethod
    def from_wire(cls, body: dict) -> Message:
        return wire.body_from_wire(cls, body, cls.TYPE, skip=("v", "type"))


@dataclass(frozen=True, eq=False)
class Ready(Message):
    """A pull credit: worker ``worker`` of ``kind`` is idle and takes one job on its own key.

    ``host`` and ``pid`` say where it runs (``locoman workers``); ``bad_messages`` is how
    many undecodable messages it has dropped so far."""

    TYPE: ClassVar[str] = "ready"
    worker: str = wire.wired(wire.check_name)
    kind: str = wire.wired(wire.check_kind)
    host: str = wire.wired(_host, default="")
    pid: int = 0
    bad_messages: int = 0


@dataclass(frozen=True, eq=False)
class Job(Message):
    """One solve: ``kind`` 'kin' = problem (8) for ``prefix`` warm-started from the parent's
    configurations; 'to' = problem (10) seeded with the prefix's kinematic configurations,
    or with ``guess``, a sibling's solved trajectory (a retry, ``coordinator.search.retry``);
    'sim' = the validated solution ``plan`` of ``prefix`` rolled out in MuJoCo.
    ``scenario_text`` is None when the worker already holds ``scenario_digest``.
    ``token`` is the lease's secret; the result must carry it back."""

    TYPE: ClassVar[str] = "job"
    job_id: int
    run_id: int
    kind: str = wire.wired(wire.check_job_kind)
    attempt: int = 0
    scenario_digest: str = wire.wired(_digest, default="")
    scenario_name: str = ""
    scenario_text: str | None = None
    prefix: str = ""
    configurations: Configurations | None = wire.wired(
        wire.optional(wire.check_configs), default=None
    )
    token: str = wire.wired(wire.check_token, default="")
    guess: Trajectory | None = wire.wired(
        wire.optional(check_trajectory), encode=Trajectory.to_arrays, default=None
    )
    plan: Trajectory | None = wire.wired(
        wire.optional(check_trajectory), encode=Trajectory.to_arrays, default=None
    )


@dataclass(frozen=True, eq=False)
class KinResult(Message):
    """Result of problem (8) for job ``job_id``: the solver's ``KinematicResult``."""

    TYPE: ClassVar[str] = "kin_result"
    job_id: int
    attempt: int
    worker: str = wire.wired(wire.check_name)
    result: KinematicResult = wire.wired(wire.check_body(KinematicResult))
    token: str = wire.wired(wire.check_token, default="")


@dataclass(frozen=True, eq=False)
class ToResult(Message):
    """Result of problem (10) for job ``job_id``: the solver's ``TrajectoryResult`` (with
    J_TO set, the trajectory in the file contract's arrays or None)."""

    TYPE: ClassVar[str] = "to_result"
    job_id: int
    attempt: int
    worker: str = wire.wired(wire.check_name)
    result: TrajectoryResult = wire.wired(wire.check_body(TrajectoryResult))
    token: str = wire.wired(wire.check_token, default="")


@dataclass(frozen=True, eq=False)
class SimResult(Message):
    """Result of a ``sim`` job ``job_id``: the rollout's ``SimulationResult`` (verdict,
    criteria, figures, the simulated motion or None)."""

    TYPE: ClassVar[str] = "sim_result"
    job_id: int
    attempt: int
    worker: str = wire.wired(wire.check_name)
    result: SimulationResult = wire.wired(wire.check_body(SimulationResult))
    token: str = wire.wired(wire.check_token, default="")


@dataclass(frozen=True, eq=False)
class JobFailed(Message):
    """The handler raised (or returned garbage): ``error`` is the one-line reason."""

    TYPE: ClassVar[str] = "job_failed"
    job_id: int
    attempt: int
    worker: str = wire.wired(wire.check_name)
    error: str = ""
    elapsed_s: float = 0.0
    token: str = wire.wired(wire.check_token, default="")


Result = KinResult | ToResult | SimResult | JobFailed
MESSAGE_TYPES: tuple[type[Message], ...] = (Ready, Job, KinResult, ToResult, SimResult, JobFailed)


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
