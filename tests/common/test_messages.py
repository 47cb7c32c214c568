"""Wire messages: msgpack round trips, and nothing but DecodeError for anything else."""

from __future__ import annotations

import dataclasses

import msgpack
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from locoman.common import wire
from locoman.common.errors import DecodeError
from locoman.common.messages import (
    MESSAGE_TYPES,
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
from locoman.common.trajectory import Trajectory

text = st.text(max_size=30)
names = st.from_regex(r"\A[A-Za-z0-9_.-]{1,40}\Z")
tokens = st.text(alphabet="0123456789abcdef", max_size=32)
ints = st.integers(min_value=-(2**62), max_value=2**62)
floats = st.floats(allow_nan=True, allow_infinity=True)
vec = hnp.arrays(np.float64, st.integers(0, 6), elements=st.floats(-1e6, 1e6))
pose = hnp.arrays(np.float64, 7, elements=st.floats(-1e3, 1e3))
configs = st.lists(st.tuples(vec, pose), max_size=4).map(tuple)
arrays = st.dictionaries(
    st.text(min_size=1, max_size=8),
    st.one_of(
        hnp.arrays(
            st.sampled_from([np.float64, np.int32, np.bool_]),
            hnp.array_shapes(max_dims=3, max_side=4),
        ),
        hnp.arrays(np.dtype("<U6"), st.integers(0, 3)),
    ),
    max_size=4,
)

SMALL_TRAJECTORY = Trajectory(
    t=np.array([0.0, 0.5, 1.0]),
    q=np.zeros((3, 8)),
    v=np.zeros((3, 7)),
    h=np.zeros((3, 6)),
    object_pose=np.zeros((3, 7)),
    object_twist=np.zeros((3, 6)),
    wrenches=np.zeros((2, 1, 6)),
    contact_points=np.zeros((2, 1, 3)),
    interfaces=("a",),
    mode_index=np.array([0, 1]),
    modes=("m0", "m1", "m2"),
    durations=np.array([0.5, 0.5]),
    scenario="name = 'x'",
    joint_names=("j",),
)
kinematic_results = st.builds(
    KinematicResult,
    feasible=st.booleans(),
    j_kin=floats,
    configurations=configs,
    solve_time_s=floats,
    iterations=ints,
    status=text,
    max_violation=floats,
    reason=st.none() | text,
    attempts=ints,
    warm=st.booleans(),
    residuals=st.dictionaries(text, floats, max_size=3),
    solver=text,
)
trajectory_results = st.builds(
    TrajectoryResult,
    validated=st.booleans(),
    valid=st.booleans(),
    j_res=floats,
    j_jerk=floats,
    durations=st.lists(floats, max_size=4).map(tuple),
    trajectory=st.sampled_from([None, SMALL_TRAJECTORY]),
    solve_time_s=floats,
    iterations=ints,
    status=text,
    residuals=st.dictionaries(text, floats, max_size=3),
    failures=st.lists(text, max_size=3).map(tuple),
    timings=st.dictionaries(text, st.one_of(floats, ints, text, st.booleans()), max_size=3),
    j_to=st.none() | floats,
    solver=text,
)
simulation_results = st.builds(
    SimulationResult,
    executed=st.booleans(),
    first_failure=text,
    criteria=st.dictionaries(text, st.booleans(), max_size=8),
    figures=st.dictionaries(text, floats, max_size=5),
    wall_time_s=floats,
    engine=text,
    trajectory=st.sampled_from([None, SMALL_TRAJECTORY]),
)

BY_TYPE = dict(
    ready=st.builds(
        Ready,
        worker=names,
        kind=st.sampled_from(["kin", "to", "any"]),
        host=text,
        pid=ints,
        bad_messages=ints,
    ),
    job=st.builds(
        Job,
        job_id=ints,
        run_id=ints,
        kind=st.sampled_from(["kin", "to", "sim"]),
        attempt=ints,
        scenario_digest=st.text(alphabet="0123456789abcdef", max_size=64),
        scenario_name=text,
        scenario_text=st.none() | text,
        prefix=text,
        configurations=st.none() | configs,
        token=tokens,
        guess=st.sampled_from([None, SMALL_TRAJECTORY]),
        plan=st.sampled_from([None, SMALL_TRAJECTORY]),
    ),
    kin_result=st.builds(
        KinResult,
        job_id=ints,
        attempt=ints,
        worker=names,
        result=kinematic_results,
        token=tokens,
    ),
    to_result=st.builds(
        ToResult,
        job_id=ints,
        attempt=ints,
        worker=names,
        result=trajectory_results,
        token=tokens,
    ),
    sim_result=st.builds(
        SimResult,
        job_id=ints,
        attempt=ints,
        worker=names,
        result=simulation_results,
        token=tokens,
    ),
    job_failed=st.builds(
        JobFailed,
        job_id=ints,
        attempt=ints,
        worker=names,
        error=text,
        elapsed_s=floats,
        token=tokens,
    ),
)
messages = st.one_of(*BY_TYPE.values())

# any value msgpack can carry: map keys of every type, ints across the 64-bit edges
scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(2**63), max_value=2**64 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=20),
    st.binary(max_size=20),
)
values = st.recursive(
    scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=5),
        st.dictionaries(scalars.filter(lambda k: not isinstance(k, float)), inner, max_size=5),
    ),
    max_leaves=25,
)
array_like = st.fixed_dictionaries(
    {
        "__nd__": st.sampled_from([1, 1, True, 2]),
        "dtype": st.one_of(st.sampled_from(["<U0", "|S0", "<f8", "|O", "<i3", "<V8"]), values),
        "shape": st.one_of(st.lists(st.integers(-2, 2**63 - 1), max_size=70), values),
        "data": st.one_of(st.binary(max_size=24), values),
    }
)
wire_values = st.one_of(values, array_like, st.lists(st.tuples(array_like, array_like)))


def _body(msg) -> dict:
    return msgpack.unpackb(msg.encode(), raw=False)


def _decodes_or_refuses(data: bytes, cls=None) -> None:
    """decode() either returns a message (of ``cls`` if given) or raises DecodeError."""
    try:
        out = decode(data)
    except DecodeError:
        return
    assert cls is None or isinstance(out, cls)


@settings(max_examples=200, deadline=None)
@given(messages)
def test_round_trip(msg):
    """decode(encode(m)) == m for every message type, numpy arrays included."""
    assert decode(msg.encode()) == msg


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=200))
def test_arbitrary_bytes_raise_only_decode_error(data):
    """Random bytes never raise anything but DecodeError."""
    _decodes_or_refuses(data)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(values)
def test_arbitrary_msgpack_values_raise_only_decode_error(value):
    """Any msgpack value (maps with keys of mixed types included) is refused cleanly."""
    _decodes_or_refuses(msgpack.packb(value, use_bin_type=True))


@pytest.mark.parametrize("cls", MESSAGE_TYPES, ids=lambda c: c.TYPE)
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_every_field_of_every_type_fuzzed(cls, data):
    """A valid message with one field replaced, dropped or an extra key: DecodeError or that type."""
    msg = data.draw(BY_TYPE[cls.TYPE])
    body = _body(msg)
    field = data.draw(st.sampled_from([f.name for f in dataclasses.fields(cls)] + ["v", "type"]))
    action = data.draw(st.sampled_from(["replace", "drop", "extra"]))
    if action == "replace":
        body[field] = data.draw(wire_values)
    elif action == "drop":
        del body[field]
    else:
        body[data.draw(scalars.filter(lambda k: not isinstance(k, float)))] = data.draw(values)
    _decodes_or_refuses(msgpack.packb(body, use_bin_type=True), cls)


@pytest.mark.parametrize("cls", MESSAGE_TYPES, ids=lambda c: c.TYPE)
@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_every_type_with_arbitrary_field_values(cls, data):
    """The right version, type and field names with arbitrary msgpack values in every field:
    DecodeError or a message of that type, never another exception."""
    names = [f.name for f in dataclasses.fields(cls)]
    shallow = st.one_of(scalars, array_like, st.lists(scalars, max_size=3))
    body = data.draw(st.fixed_dictionaries({n: shallow for n in names}))
    body.update(v=VERSION, type=cls.TYPE)
    _decodes_or_refuses(msgpack.packb(body, use_bin_type=True), cls)


_KIN = KinResult(
    job_id=1,
    attempt=1,
    worker="w",
    result=KinematicResult(True, 0.1, ((np.zeros(3), np.zeros(7)),), iterations=1, status="ok"),
    token="t",
)


@pytest.mark.parametrize(
    ("change", "needle"),
    [
        ({"dtype": "<U0", "shape": [0, 2**62], "data": b""}, "not allowed"),
        ({"shape": [1] * 70}, "at most"),
        ({"shape": [float("inf")]}, "not a list of sizes"),
        ({"shape": [2**31, 2**31]}, "does not fit"),
        ({"dtype": "|O"}, "not allowed"),
        ({"dtype": "<i3"}, "not allowed"),
        ({"data": b"\x00" * 5}, "does not fit"),
        ({"data": "text"}, "must be bytes"),
    ],
)
def test_hostile_arrays_are_refused(change, needle):
    """The array headers that used to kill a process (<U0, 2**62, 70 dims, inf) are refused."""
    body = _body(_KIN)
    body["result"]["configurations"][0][0].update(change)
    with pytest.raises(DecodeError, match=needle):
        decode(msgpack.packb(body, use_bin_type=True))


@pytest.mark.parametrize("worker", ["", "a/b", "*", "w" * 129, "x y", 7])
def test_wire_names_are_validated(worker):
    """A worker id that could not be one chunk of a key expression is refused at decode."""
    body = {"v": VERSION, "type": "ready", "worker": worker, "kind": "kin"}
    body.update(host="h", pid=1, bad_messages=0)
    with pytest.raises(DecodeError, match="ready.worker"):
        decode(msgpack.packb(body))


@pytest.mark.parametrize(
    ("body", "needle"),
    [
        ({"v": VERSION, "type": "nope"}, "unknown message type"),
        ({"v": 99, "type": "ready", "worker": "w", "kind": "kin"}, "unsupported message version"),
        (
            {"v": VERSION, "type": "ready", "worker": 3, "kind": "kin", "host": "", "pid": 1}
            | {"bad_messages": 0},
            "ready.worker",
        ),
        ({"v": VERSION, "type": "ready", "worker": "w"}, "missing fields"),
        ({"v": VERSION, "type": "ready", 1: 2, "worker": "w"}, "must be a string"),
        ([1, 2, 3], "expected a msgpack map"),
    ],
)
def test_decode_error_names_the_problem(body, needle):
    """Unknown type, bad version, bad or missing field: a DecodeError that says which."""
    with pytest.raises(DecodeError, match=needle):
        decode(msgpack.packb(body))


def test_ints_beyond_64_bits_are_refused():
    """A job id outside the signed 64-bit range (SQLite's INTEGER) is refused at decode."""
    body = _body(_KIN)
    body["job_id"] = 2**64 - 1
    with pytest.raises(DecodeError, match="64-bit"):
        decode(msgpack.packb(body))


def test_encoding_refuses_object_arrays():
    """Object arrays cannot be encoded (no pickle on the wire or in the store)."""
    with pytest.raises(TypeError):
        wire.to_wire({"x": np.array([object()])})


RESULT_MESSAGE = {KinematicResult: "kin_result", TrajectoryResult: "to_result",
                  SimulationResult: "sim_result"}  # fmt: skip


@pytest.mark.parametrize("cls", list(RESULT_MESSAGE), ids=lambda c: c.__name__)
@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_every_result_field_fuzzed(cls, data):
    """A result body with one field replaced, dropped or an extra key: DecodeError or a
    message of that type."""
    msg = data.draw(BY_TYPE[RESULT_MESSAGE[cls]])
    body = _body(msg)
    field = data.draw(st.sampled_from(sorted(body["result"])))
    action = data.draw(st.sampled_from(["replace", "drop", "extra"]))
    if action == "replace":
        body["result"][field] = data.draw(wire_values)
    elif action == "drop":
        del body["result"][field]
    else:
        body["result"][data.draw(scalars.filter(lambda k: not isinstance(k, float)))] = 1
    _decodes_or_refuses(msgpack.packb(body, use_bin_type=True), type(msg))


def test_wire_schema_is_the_dataclass_fields():
    """A result's wire fields are its dataclass fields minus the local (solver-only) ones."""
    pairs = ((KinematicResult, set()), (TrajectoryResult, {"x", "lam"}), (SimulationResult, set()))
    for cls, local in pairs:
        names = {f.name for f in dataclasses.fields(cls)}
        assert set(wire.schema(cls)) == names - local
    assert set(wire.schema(Job)) == {f.name for f in dataclasses.fields(Job)}


def test_solver_field_travels():
    """The ``solver`` of both results crosses the wire (default "ipopt")."""
    assert KinematicResult(True, 0.0, ()).solver == "ipopt"
    msg = ToResult(
        job_id=1,
        attempt=1,
        worker="w",
        result=TrajectoryResult(True, True, 0, 0, [1.0], SMALL_TRAJECTORY, solver="other"),
    )
    back = decode(msg.encode())
    assert back.result.solver == "other" and back.result.trajectory == SMALL_TRAJECTORY
