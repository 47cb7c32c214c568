"""The views as JSON: no NaN or infinity leaves the server."""

from __future__ import annotations

import json
import math

from locoman.coordinator.dashboard.jsonable import finite


def test_non_finite_numbers_become_null_at_any_depth():
    """NaN and ±inf become None inside dicts, lists and tuples; everything else stays, and
    the result is strict JSON."""
    doc = {"a": math.nan, "b": [1.5, math.inf, (2, -math.inf)], "c": {"d": "x", "e": None}}
    out = finite(doc)
    assert out == {"a": None, "b": [1.5, None, [2, None]], "c": {"d": "x", "e": None}}
    assert json.loads(json.dumps(out, allow_nan=False)) == out
