"""The views as JSON values: JSON has no NaN or infinity (a browser's ``JSON.parse``
refuses them), so a non-finite number goes out as null."""

from __future__ import annotations

import math


def finite(value):
    """``value`` (dicts, lists, tuples, scalars) with every NaN or infinite float in it
    replaced by None; tuples become lists, as in JSON."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [finite(v) for v in value]
    return value
