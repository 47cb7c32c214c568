"""The store's blobs: configurations and trajectories round-trip; bad blobs are refused."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings

from locoman.common.errors import DecodeError
from locoman.coordinator.store import codec
from tests.common.test_messages import arrays, configs


@settings(max_examples=50, deadline=None)
@given(configs, arrays)
def test_blob_round_trip(c, a):
    """The configuration and array blobs round-trip exactly."""
    back = codec.decode_configurations(codec.encode_configurations(c))
    assert len(back) == len(c) and all(
        np.array_equal(x[0], y[0]) and np.array_equal(x[1], y[1])
        for x, y in zip(back, c, strict=True)
    )
    b = codec.decode_arrays(codec.encode_arrays(a))
    assert b.keys() == a.keys()
    assert all(b[k].dtype == a[k].dtype and b[k].tobytes() == a[k].tobytes() for k in a)


@pytest.mark.parametrize("blob", [b"", b"\xc1", b"\x93\x01\x02\x03"])
def test_bad_blobs_raise_decode_error(blob):
    """A blob that is not one of ours is a DecodeError, nothing else."""
    with pytest.raises(DecodeError):
        codec.decode_configurations(blob)
    with pytest.raises(DecodeError):
        codec.decode_arrays(blob)
