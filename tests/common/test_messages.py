"""Wire messages: msgpack round trips (hypothesis) and clear DecodeErrors."""

from __future__ import annotations

import msgpack
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from common.errors import DecodeError
from common.messages import (
    Job,
    JobFailed,
    KinResult,
    Ready,
    ToResult,
    decode,
    decode_arrays,
    decode_configurations,
    encode_arrays,
    encode_configurations,
)

text = st.text(max_size=30)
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

messages = st.one_of(
    st.builds(Ready, worker=text, kind=st.sampled_from(["kin", "to", "any"])),
    st.builds(
        Job,
        job_id=ints,
        run_id=ints,
        kind=st.sampled_from(["kin", "to"]),
        attempt=ints,
        scenario_name=text,
        scenario_text=text,
        prefix=text,
        configurations=st.none() | configs,
    ),
    st.builds(
        KinResult,
        job_id=ints,
        attempt=ints,
        worker=text,
        feasible=st.booleans(),
        j_kin=floats,
        configurations=configs,
        solve_time_s=floats,
        iterations=ints,
        status=text,
        max_violation=floats,
        reason=st.none() | text,
    ),
    st.builds(
        ToResult,
        job_id=ints,
        attempt=ints,
        worker=text,
        converged=st.booleans(),
        valid=st.booleans(),
        j_res=floats,
        j_jerk=floats,
        durations=st.lists(floats, max_size=4).map(tuple),
        trajectory=st.none() | arrays,
        solve_time_s=floats,
        iterations=ints,
        status=text,
        residuals=st.dictionaries(text, floats, max_size=3),
    ),
    st.builds(JobFailed, job_id=ints, attempt=ints, worker=text, error=text, elapsed_s=floats),
)


@settings(max_examples=200, deadline=None)
@given(messages)
def test_round_trip(msg):
    """decode(encode(m)) == m for every message type, numpy arrays included."""
    assert decode(msg.encode()) == msg


@settings(max_examples=50, deadline=None)
@given(configs, arrays)
def test_blob_round_trip(c, a):
    """The store's configuration and trajectory blobs round-trip."""
    back = decode_configurations(encode_configurations(c))
    assert len(back) == len(c) and all(
        np.array_equal(x[0], y[0]) for x, y in zip(back, c, strict=True)
    )
    b = decode_arrays(encode_arrays(a))
    assert b.keys() == a.keys()
    assert all(b[k].dtype == a[k].dtype and b[k].tobytes() == a[k].tobytes() for k in a)


@settings(max_examples=100, deadline=None)
@given(st.binary(max_size=64))
def test_garbage_raises_decode_error(data):
    """Random bytes never decode to anything but a DecodeError (or, rarely, a message)."""
    try:
        decode(data)
    except DecodeError:
        pass


@pytest.mark.parametrize(
    ("body", "needle"),
    [
        ({"v": 1, "type": "nope"}, "unknown message type"),
        ({"v": 99, "type": "ready", "worker": "w", "kind": "kin"}, "unsupported message version"),
        ({"v": 1, "type": "ready", "worker": 3, "kind": "kin"}, "ready.worker"),
        ({"v": 1, "type": "ready", "worker": "w"}, "missing fields"),
        ({"v": 1, "type": "ready", "worker": "w", "kind": "gpu"}, "ready.kind"),
        ([1, 2, 3], "expected a msgpack map"),
    ],
)
def test_decode_error_names_the_problem(body, needle):
    """Unknown type, bad version, bad or missing field: a DecodeError that says which."""
    with pytest.raises(DecodeError, match=needle):
        decode(msgpack.packb(body))


def test_bad_arrays_are_refused():
    """Object dtypes and truncated array data are refused on decode."""
    good = KinResult(
        job_id=1,
        attempt=1,
        worker="w",
        feasible=True,
        j_kin=0.1,
        configurations=((np.zeros(3), np.zeros(7)),),
        solve_time_s=0.0,
        iterations=1,
        status="ok",
        max_violation=0.0,
    ).encode()
    body = msgpack.unpackb(good)
    body["configurations"][0][0]["data"] = b"\x00" * 5
    with pytest.raises(DecodeError, match="does not fit"):
        decode(msgpack.packb(body))
    body["configurations"][0][0]["dtype"] = "|O"
    with pytest.raises(DecodeError, match="not allowed"):
        decode(msgpack.packb(body))
    with pytest.raises(TypeError):
        encode_arrays({"x": np.array([object()])})
