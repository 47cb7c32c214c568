"""Generated bad wire messages for the live fuzz test (seeded ``random``, no hypothesis:
tens of thousands are needed in seconds).

``bad(rng, key)`` returns bytes that the process listening on ``key`` must drop as a bad
message: undecodable bytes, msgpack values that are no message, valid messages with one
field broken (hostile arrays, 2**64 ids, '' worker ids, mixed-type keys, unknown
versions and types), or a well-formed message of a type that does not belong on that
key. Each candidate is checked against ``common.messages.decode`` first, so the count
of what was sent is exactly what the receiver must count.
"""

from __future__ import annotations

import random

import msgpack
import numpy as np

from locoman.common.errors import DecodeError
from locoman.common.messages import (
    VERSION,
    Job,
    JobFailed,
    KinResult,
    Ready,
    SimResult,
    ToResult,
    decode,
)
from locoman.common.results import KinematicResult, SimulationResult, TrajectoryResult

EXPECTED = {
    "ready": (Ready,),
    "results": (KinResult, ToResult, SimResult, JobFailed),
    "jobs": (Job,),
}

_ARR = {"__nd__": 1, "dtype": "<f8", "shape": [3], "data": b"\x00" * 24}
TEMPLATES = [
    Ready(worker="w", kind="kin", host="h", pid=1, bad_messages=0),
    Job(
        job_id=1,
        run_id=1,
        kind="kin",
        attempt=1,
        scenario_digest="d" * 64,
        scenario_name="s",
        scenario_text="t",
        prefix="p",
        configurations=((np.zeros(3), np.zeros(7)),),
        token="t" * 32,
    ),
    KinResult(
        job_id=1,
        attempt=1,
        worker="w",
        result=KinematicResult(True, 0.5, ((np.zeros(3), np.zeros(7)),), status="ok"),
        token="t" * 32,
    ),
    ToResult(
        job_id=1,
        attempt=1,
        worker="w",
        result=TrajectoryResult(
            True, True, 0.0, 0.0, [0.5], None, status="ok", residuals={"a": 0.0}, j_to=0.0
        ),
        token="t" * 32,
    ),
    SimResult(
        job_id=1,
        attempt=1,
        worker="w",
        result=SimulationResult(
            False, "saturation", {"saturation": False}, {"foot_slip": 0.0}, 1.0, "mujoco"
        ),
        token="t" * 32,
    ),
    JobFailed(job_id=1, attempt=1, worker="w", error="e", elapsed_s=0.0, token="t" * 32),
]
HOSTILE_ARRAYS = [
    {**_ARR, "dtype": "<U0", "shape": [0, 2**62], "data": b""},
    {**_ARR, "shape": [1] * 70, "data": b"\x00" * 8},
    {**_ARR, "shape": [float("inf")]},
    {**_ARR, "dtype": "|O"},
    {**_ARR, "shape": [-1]},
    {**_ARR, "data": b"\x00" * 5},
    {**_ARR, "__nd__": True, "extra": 1},
]


def _value(rng: random.Random, depth: int = 0):
    pick = rng.randrange(10 if depth < 3 else 7)
    if pick == 0:
        return None
    if pick == 1:
        return rng.random() < 0.5
    if pick == 2:
        return rng.choice([0, -1, 1, 2**63 - 1, -(2**63), 2**64 - 1, rng.randrange(-1000, 1000)])
    if pick == 3:
        return rng.choice([0.0, -0.0, float("nan"), float("inf"), rng.uniform(-1e9, 1e9)])
    if pick == 4:
        return "".join(rng.choice("ab/*$ \x00é") for _ in range(rng.randrange(8)))
    if pick == 5:
        return rng.randbytes(rng.randrange(12))
    if pick == 6:
        return rng.choice(HOSTILE_ARRAYS)
    if pick == 7:
        return [_value(rng, depth + 1) for _ in range(rng.randrange(4))]
    keys = [rng.choice([1, None, b"k", "v", "type", "x", True, -5]) for _ in range(3)]
    return {k: _value(rng, depth + 1) for k in keys}


def _mutated(rng: random.Random) -> bytes:
    body = msgpack.unpackb(rng.choice(TEMPLATES).encode(), raw=False)
    how = rng.randrange(6)
    field = rng.choice(sorted(body))
    if how == 0:
        body[field] = _value(rng)
    elif how == 1:
        del body[field]
    elif how == 2:
        body[rng.choice([1, None, b"k", 2.5, "extra"])] = _value(rng)
    elif how == 3:
        body["v"] = rng.choice([VERSION - 1, VERSION + 1, "2", None, 2.0])
    elif how == 4:
        body["worker" if "worker" in body else "type"] = rng.choice(["", "a/b", "*", "x" * 200])
    else:
        if "configurations" in body:
            body["configurations"] = [[rng.choice(HOSTILE_ARRAYS), _ARR]]
        elif "result" in body and "configurations" in body["result"]:
            body["result"]["configurations"] = [[rng.choice(HOSTILE_ARRAYS), _ARR]]
        elif "result" in body:
            body["result"][rng.choice(sorted(body["result"]))] = _value(rng)
        else:
            body["job_id"] = rng.choice([2**64 - 1, -(2**63), "1", 1.5, None])
    return msgpack.packb(body, use_bin_type=True)


def _wrong_type(rng: random.Random, key: str) -> bytes:
    others = [m for m in TEMPLATES if not isinstance(m, EXPECTED[key])]
    return rng.choice(others).encode()


def _candidate(rng: random.Random, key: str) -> bytes:
    pick = rng.randrange(4)
    if pick == 0:
        return rng.randbytes(rng.randrange(64))
    if pick == 1:
        return msgpack.packb(_value(rng), use_bin_type=True)
    if pick == 2:
        return _mutated(rng)
    return _wrong_type(rng, key)


def bad(rng: random.Random, key: str) -> bytes:
    """One message the listener on ``key`` (ready, results or jobs) must count as bad."""
    while True:
        data = _candidate(rng, key)
        try:
            msg = decode(data)
        except DecodeError:
            return data
        if not isinstance(msg, EXPECTED[key]):
            return data


def forged_kin(job_id: int, worker: str, token: str, attempt: int = 1) -> KinResult:
    """A well-formed kinematic result claiming success: what a forger would post."""
    return KinResult(
        job_id=job_id,
        attempt=attempt,
        worker=worker,
        result=KinematicResult(True, 0.0, (), status="forged"),
        token=token,
    )
