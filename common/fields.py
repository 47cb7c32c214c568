"""Typed readers for nested TOML tables that fail with one line naming file and field.

Every reader takes a ``Fields`` view (a table plus its dotted path) so a scenario
loader reads like a schema, and every error reads
``scenarios/x.toml: object.mass: must be > 0, got -1.0``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from locoman.common.errors import ScenarioError


@dataclass(frozen=True)
class Fields:
    """A view on one TOML table: ``source`` names the file, ``path`` the table."""

    table: dict[str, Any]
    source: str
    path: str = ""

    def where(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def fail(self, key: str, message: str) -> ScenarioError:
        return ScenarioError(f"{self.source}: {self.where(key)}: {message}")

    def check_keys(self, allowed: Sequence[str]) -> None:
        """Reject keys this table does not define (typos must not be silently ignored)."""
        for key in self.table:
            if key not in allowed:
                raise self.fail(key, f"unknown key; valid keys: {', '.join(allowed)}")

    def has(self, key: str) -> bool:
        return key in self.table

    def _get(self, key: str, default: Any) -> Any:
        if key in self.table:
            return self.table[key]
        if default is _REQUIRED:
            raise self.fail(key, "missing")
        return default

    def sub(self, key: str, required: bool = True) -> Fields:
        value = self._get(key, _REQUIRED if required else {})
        if not isinstance(value, dict):
            raise self.fail(key, f"must be a table, got {type(value).__name__}")
        return Fields(value, self.source, self.where(key))

    def string(self, key: str, default: Any = None, choices: Sequence[str] | None = None) -> str:
        value = self._get(key, _REQUIRED if default is None else default)
        if not isinstance(value, str) or not value:
            raise self.fail(key, f"must be a non-empty string, got {value!r}")
        if choices is not None and value not in choices:
            raise self.fail(key, f"unknown value {value!r}; valid: {', '.join(choices)}")
        return value

    def number(
        self,
        key: str,
        default: Any = None,
        low: float | None = None,
        high: float | None = None,
        strict_low: bool = False,
    ) -> float:
        value = self._get(key, _REQUIRED if default is None else default)
        return _number(self, key, value, low, high, strict_low)

    def integer(self, key: str, default: Any = None, low: int | None = None) -> int:
        value = self._get(key, _REQUIRED if default is None else default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(key, f"must be an integer, got {value!r}")
        if low is not None and value < low:
            raise self.fail(key, f"must be >= {low}, got {value}")
        return value

    def vector(
        self,
        key: str,
        length: int,
        default: Any = None,
        low: float | None = None,
        strict_low: bool = False,
    ) -> tuple[float, ...]:
        value = self._get(key, _REQUIRED if default is None else default)
        if not isinstance(value, list | tuple) or len(value) != length:
            raise self.fail(key, f"must be a list of {length} numbers, got {value!r}")
        return tuple(_number(self, key, v, low, None, strict_low) for v in value)

    def interval(
        self, key: str, default: Any = None, low: float | None = None
    ) -> tuple[float, float]:
        lo, hi = self.vector(key, 2, default, low)
        if not lo <= hi:
            raise self.fail(key, f"must be [low, high] with low <= high, got [{lo}, {hi}]")
        return lo, hi

    def boolean(self, key: str, default: Any = None) -> bool:
        value = self._get(key, _REQUIRED if default is None else default)
        if not isinstance(value, bool):
            raise self.fail(key, f"must be true or false, got {value!r}")
        return value

    def strings(self, key: str, default: Any = None) -> tuple[str, ...]:
        value = self._get(key, _REQUIRED if default is None else default)
        if not isinstance(value, list) or not all(isinstance(v, str) and v for v in value):
            raise self.fail(key, f"must be a list of strings, got {value!r}")
        return tuple(value)


_REQUIRED = object()


def _number(
    f: Fields, key: str, value: Any, low: float | None, high: float | None, strict_low: bool
) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise f.fail(key, f"must be a finite number, got {value!r}")
    value = float(value)
    if low is not None and (value <= low if strict_low else value < low):
        raise f.fail(key, f"must be {'>' if strict_low else '>='} {low}, got {value}")
    if high is not None and value > high:
        raise f.fail(key, f"must be <= {high}, got {value}")
    return value
