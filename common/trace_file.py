"""The trace file: a recorded search's answers, for the ``replay`` test solver.

A ``Trace`` holds what the replay solver answers from (``workers.replay``): the
``KinematicResult`` of every recorded prefix with its depth, and the ``TrajectoryResult``s
of every recorded TO job of a prefix with its depth and ``retry`` (the job carried a
sibling's guess). The coordinator builds one from a search database
(``coordinator.trace``, ``locoman trace``); workers only read the file, so they never
touch the database.

On disk a trace is one msgpack map, no pickle::

    {"format": "locoman-trace", "v": 1, "source": str,
     "kin": [{"prefix": str, "depth": int, "result": <KinematicResult wire map>}, ...],
     "to":  [{"prefix": str, "depth": int, "retry": bool,
              "result": <TrajectoryResult wire map>}, ...]}

The result maps are the very bodies of the ``KinResult``/``ToResult`` messages
(``common.wire``), every field checked on the way in. ``decode`` raises ``DecodeError``
(one line naming what is wrong) and nothing else, whatever the bytes. The ``to`` list
keeps the recording's order: the first record of a prefix is its first answer.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import msgpack

from locoman.common import wire
from locoman.common.errors import DecodeError
from locoman.common.results import KinematicResult, TrajectoryResult

FORMAT = "locoman-trace"
VERSION = 1
"""1: kin results by prefix with depth, TO records by prefix with depth and ``retry``."""
SUFFIX = ".trace"
KINDS = ("kin", "to")


@dataclass(frozen=True)
class ToRecord:
    """One recorded TO answer; ``retry``: its job carried a sibling's guess."""

    result: TrajectoryResult
    retry: bool

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return self.retry == other.retry and self.result == other.result

    __hash__ = None  # type: ignore[assignment]


@dataclass(frozen=True, eq=False)
class Trace:
    """The recorded answers of a search, by prefix text (``"m0;m1;…"``) and by depth.

    ``kin``: prefix -> its kinematic result; ``to``: prefix -> its TO records, in the
    recording's order; ``kin_depth``/``to_depth``: prefix -> depth (modes minus one).
    ``source``: where it was recorded (a database and run, free text).
    """

    kin: dict[str, KinematicResult] = field(default_factory=dict)
    to: dict[str, tuple[ToRecord, ...]] = field(default_factory=dict)
    kin_depth: dict[str, int] = field(default_factory=dict)
    to_depth: dict[str, int] = field(default_factory=dict)
    source: str = ""

    def __post_init__(self) -> None:
        if self.kin.keys() != self.kin_depth.keys():
            raise ValueError("Trace: kin and kin_depth must name the same prefixes")
        if self.to.keys() != self.to_depth.keys():
            raise ValueError("Trace: to and to_depth must name the same prefixes")

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return (
            self.source == other.source
            and self.kin_depth == other.kin_depth
            and self.to_depth == other.to_depth
            and self.kin == other.kin
            and {p: list(r) for p, r in self.to.items()}
            == {p: list(r) for p, r in other.to.items()}
        )

    __hash__ = None  # type: ignore[assignment]

    def prefixes(self, kind: str, depth: int) -> list[str]:
        """The recorded prefixes of ``kind`` ('kin' or 'to') at ``depth``, sorted."""
        if kind not in KINDS:
            raise ValueError(f"kind {kind!r}: expected one of {', '.join(KINDS)}")
        depths = self.kin_depth if kind == "kin" else self.to_depth
        return sorted(p for p, d in depths.items() if d == depth)

    def encode(self) -> bytes:
        """The trace -> msgpack bytes (the file's content)."""
        body = {
            "format": FORMAT,
            "v": VERSION,
            "source": self.source,
            "kin": [
                {"prefix": p, "depth": self.kin_depth[p], "result": wire.body_to_wire(r)}
                for p, r in self.kin.items()
            ],
            "to": [
                {
                    "prefix": p,
                    "depth": self.to_depth[p],
                    "retry": rec.retry,
                    "result": wire.body_to_wire(rec.result),
                }
                for p, records in self.to.items()
                for rec in records
            ],
        }
        return msgpack.packb(body, use_bin_type=True)

    @classmethod
    def decode(cls, data: bytes) -> Trace:
        """Bytes -> the trace; ``DecodeError`` (and only that) for anything that is not one."""
        try:
            return _decode(data)
        except DecodeError:
            raise
        except Exception as exc:  # a checker bug must not escape as another type
            raise DecodeError(f"undecodable trace ({type(exc).__name__})") from None

    def save(self, path: str | Path) -> None:
        """Write the trace to ``path`` (through a temporary file: never half written)."""
        p = Path(path)
        tmp = p.with_name(f".{p.name}.tmp")
        tmp.write_bytes(self.encode())
        tmp.replace(p)

    @classmethod
    def load(cls, path: str | Path) -> Trace:
        """Read the trace file ``path``; ``DecodeError`` naming the file when it is not one
        (``OSError`` when it cannot be read)."""
        p = Path(path)
        try:
            return cls.decode(p.read_bytes())
        except DecodeError as exc:
            raise DecodeError(f"{p}: not a trace file ({exc})") from None


def _decode(data: bytes) -> Trace:
    try:
        body = msgpack.unpackb(bytes(data), raw=False, strict_map_key=False)
    except Exception as exc:  # msgpack raises several unrelated types
        raise DecodeError(f"not msgpack: {type(exc).__name__}") from None
    if not isinstance(body, dict) or body.get("format") != FORMAT:
        raise DecodeError(f"no {FORMAT!r} format marker")
    version = body.get("v")
    if type(version) is not int or version != VERSION:
        shown = version if isinstance(version, int | str | None) else type(version).__name__
        raise DecodeError(f"unsupported trace version {shown!r} (this build reads {VERSION})")
    extra = sorted(str(k)[:40] for k in body.keys() - {"format", "v", "source", "kin", "to"})
    if extra:
        raise DecodeError(f"unknown trace fields {extra[:5]}")
    source = wire.check_str(body.get("source"), "source")
    kin: dict[str, KinematicResult] = {}
    kin_depth: dict[str, int] = {}
    for i, entry in enumerate(_entries(body, "kin")):
        where = f"kin[{i}]"
        prefix, depth = _prefix_depth(entry, where, ("prefix", "depth", "result"))
        if prefix in kin:
            raise DecodeError(f"{where}: prefix {prefix[:60]!r} recorded twice")
        kin[prefix] = wire.body_from_wire(KinematicResult, entry["result"], f"{where}.result")
        kin_depth[prefix] = depth
    to: dict[str, list[ToRecord]] = {}
    to_depth: dict[str, int] = {}
    for i, entry in enumerate(_entries(body, "to")):
        where = f"to[{i}]"
        prefix, depth = _prefix_depth(entry, where, ("prefix", "depth", "retry", "result"))
        if to_depth.get(prefix, depth) != depth:
            raise DecodeError(f"{where}: prefix {prefix[:60]!r} at two depths")
        result = wire.body_from_wire(TrajectoryResult, entry["result"], f"{where}.result")
        retry = wire.check_bool(entry["retry"], f"{where}.retry")
        to.setdefault(prefix, []).append(ToRecord(result, retry))
        to_depth[prefix] = depth
    return Trace(
        kin=kin,
        to={p: tuple(r) for p, r in to.items()},
        kin_depth=kin_depth,
        to_depth=to_depth,
        source=source,
    )


def _entries(body: dict, kind: str) -> list:
    entries = body.get(kind)
    if not isinstance(entries, list):
        raise DecodeError(f"{kind}: expected a list of records")
    return entries


def _prefix_depth(entry: Any, where: str, keys: tuple[str, ...]) -> tuple[str, int]:
    if not isinstance(entry, dict) or set(entry) != set(keys):
        raise DecodeError(f"{where}: expected a map of exactly {', '.join(keys)}")
    prefix = wire.check_str(entry["prefix"], f"{where}.prefix")
    depth = wire.check_int(entry["depth"], f"{where}.depth")
    if not prefix or depth < 0:
        raise DecodeError(f"{where}: an empty prefix or a negative depth")
    return prefix, depth
