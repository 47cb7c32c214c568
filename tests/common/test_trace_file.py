"""The trace file: msgpack round trips, and one-line DecodeErrors for anything else."""

from __future__ import annotations

import msgpack
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from locoman.common.errors import DecodeError
from locoman.common.results import KinematicResult, TrajectoryResult
from locoman.common.trace_file import FORMAT, VERSION, ToRecord, Trace
from tests.common.test_messages import (
    SMALL_TRAJECTORY,
    kinematic_results,
    trajectory_results,
    values,
)

modes = st.sampled_from(["ds", "ls", "rs", "ds+lh", "ds+lh+rh"])
prefixes = st.lists(modes, min_size=1, max_size=4).map(";".join)


@st.composite
def traces(draw) -> Trace:
    kin = draw(st.dictionaries(prefixes, kinematic_results, max_size=4))
    to = draw(
        st.dictionaries(
            prefixes,
            st.lists(
                st.builds(ToRecord, result=trajectory_results, retry=st.booleans()),
                min_size=1,
                max_size=3,
            ).map(tuple),
            max_size=3,
        )
    )
    return Trace(
        kin=kin,
        to=to,
        kin_depth={p: p.count(";") for p in kin},
        to_depth={p: p.count(";") for p in to},
        source=draw(st.text(max_size=20)),
    )


def _small() -> Trace:
    """A fixed trace: one kin answer, one TO record (a retry)."""
    kin = KinematicResult(feasible=False, j_kin=1.0, configurations=(), solver="replay")
    to = TrajectoryResult(
        validated=True,
        valid=True,
        j_res=1e-7,
        j_jerk=2.0,
        durations=(0.5,),
        trajectory=SMALL_TRAJECTORY,
        j_to=0.1,
    )
    return Trace(
        kin={"ds;ls": kin},
        to={"ds;ls": (ToRecord(to, retry=True),)},
        kin_depth={"ds;ls": 1},
        to_depth={"ds;ls": 1},
        source="test",
    )


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(traces())
def test_round_trip(trace):
    """decode(encode(t)) == t for any trace: every result field, depth, retry, the order."""
    back = Trace.decode(trace.encode())
    assert back == trace
    assert list(back.to) == list(trace.to) and list(back.kin) == list(trace.kin)


def test_save_and_load_round_trip(tmp_path):
    """A saved trace loads back equal; prefixes() lists a kind's prefixes at a depth."""
    trace = _small()
    path = tmp_path / "t.trace"
    trace.save(path)
    back = Trace.load(path)
    assert back == trace
    assert back.prefixes("kin", 1) == ["ds;ls"] and back.prefixes("to", 0) == []
    assert back.to["ds;ls"][0].retry is True


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=200))
def test_arbitrary_bytes_raise_only_decode_error(data):
    """Any bytes decode to a trace or raise DecodeError, nothing else."""
    try:
        Trace.decode(data)
    except DecodeError:
        pass


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(values)
def test_arbitrary_msgpack_values_raise_only_decode_error(value):
    """Any msgpack value raises DecodeError, nothing else (none is a trace)."""
    with pytest.raises(DecodeError):
        Trace.decode(msgpack.packb(value, use_bin_type=True))


def _body() -> dict:
    return msgpack.unpackb(_small().encode(), raw=False)


@pytest.mark.parametrize(
    "change, needle",
    [
        (lambda b: {**b, "v": VERSION + 1}, f"unsupported trace version {VERSION + 1}"),
        (lambda b: {**b, "v": "1"}, "unsupported trace version '1'"),
        (lambda b: {k: v for k, v in b.items() if k != "format"}, f"no {FORMAT!r} format"),
        (lambda b: {**b, "extra": 1}, "unknown trace fields ['extra']"),
        (lambda b: {**b, "kin": {}}, "kin: expected a list of records"),
        (lambda b: {**b, "kin": [{"prefix": "ds"}]}, "kin[0]: expected a map of exactly"),
        (lambda b: {**b, "kin": b["kin"] * 2}, "kin[1]: prefix 'ds;ls' recorded twice"),
        (
            lambda b: {**b, "to": [{**b["to"][0], "depth": -1}]},
            "to[0]: an empty prefix or a negative depth",
        ),
        (lambda b: {**b, "to": [{**b["to"][0], "retry": 1}]}, "to[0].retry"),
        (
            lambda b: {**b, "kin": [{**b["kin"][0], "result": {"feasible": True}}]},
            "kin[0].result: missing fields",
        ),
    ],
)
def test_decode_error_names_the_problem(change, needle):
    """A malformed trace (another version, no marker, a bad record) is one DecodeError line
    naming what is wrong."""
    with pytest.raises(DecodeError) as err:
        Trace.decode(msgpack.packb(change(_body()), use_bin_type=True))
    assert needle in str(err.value) and "\n" not in str(err.value)


def test_truncated_file_is_one_line_naming_the_file(tmp_path):
    """A trace file cut short (at any byte) fails to load with one line naming the file."""
    data = _small().encode()
    path = tmp_path / "cut.trace"
    for n in range(0, len(data), max(1, len(data) // 50)):
        path.write_bytes(data[:n])
        with pytest.raises(DecodeError) as err:
            Trace.load(path)
        assert str(err.value).startswith(f"{path}: not a trace file (")
        assert "\n" not in str(err.value)
