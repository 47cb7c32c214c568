"""Field codecs of the wire messages: numpy arrays, checked scalars, names, equality,
and the wire schema of a dataclass derived from its fields (``schema``).

A numpy array travels as a map ``{"__nd__": 1, "dtype": str, "shape": [...], "data":
bytes}`` (numeric, bool and fixed-width string dtypes only). Every checker takes the
decoded msgpack value and a ``where`` (``"kin_result.configurations[0].q"``) and either
returns the Python value or raises ``DecodeError`` naming ``where``; none of them lets
any other exception out, whatever the input (tests/common/test_messages.py fuzzes them).

A message or a result travels as the map of its dataclass fields: ``schema(cls)`` takes
the checker of each field from its type (``bool``, ``int``, ``float``, ``str`` and
``X | None`` of those) or from ``wired(check)`` in its declaration; a ``local()``
field stays in the process. So the fields are declared once, in the dataclass.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import re
import typing
from collections.abc import Callable
from typing import Any

import numpy as np

from locoman.common.errors import DecodeError

ARRAY_KINDS = "?biufcUS"
MAX_DIMS = 8
MAX_NAME = 128
MAX_TOKEN = 64
INT64 = (-(2**63), 2**63 - 1)
_DTYPE = re.compile(r"^[<>|=]?[?biufcUS]\d{1,9}$")
NAME = re.compile(r"^[A-Za-z0-9_.-]{1,128}$")
"""A cluster name or worker id: it becomes one chunk of a Zenoh key expression."""


def array_to_wire(a: np.ndarray) -> dict:
    a = np.asarray(a)
    a = np.ascontiguousarray(a).reshape(a.shape)  # ascontiguousarray makes 0-d arrays 1-d
    if a.dtype.kind not in ARRAY_KINDS:
        raise TypeError(f"array dtype {a.dtype} cannot go on the wire")
    return {"__nd__": 1, "dtype": a.dtype.str, "shape": list(a.shape), "data": a.tobytes()}


def array_from_wire(obj: Any, where: str) -> np.ndarray:
    """The inverse of ``array_to_wire``; header, dtype, shape and size are all checked."""
    if not isinstance(obj, dict) or obj.get("__nd__") != 1 or len(obj) != 4:
        raise DecodeError(f"{where}: expected an encoded numpy array")
    dtype_text, shape_list, data = obj.get("dtype"), obj.get("shape"), obj.get("data")
    if not isinstance(dtype_text, str) or not _DTYPE.match(dtype_text):
        raise DecodeError(f"{where}: array dtype {dtype_text!r} not allowed on the wire")
    try:
        dtype = np.dtype(dtype_text)
    except (TypeError, ValueError):
        raise DecodeError(f"{where}: array dtype {dtype_text!r} not allowed on the wire") from None
    if dtype.kind not in ARRAY_KINDS or dtype.itemsize == 0:
        raise DecodeError(f"{where}: array dtype {dtype_text!r} not allowed on the wire")
    if not isinstance(shape_list, list) or len(shape_list) > MAX_DIMS:
        raise DecodeError(f"{where}: array shape must be a list of at most {MAX_DIMS} sizes")
    if not all(type(n) is int and 0 <= n < 2**32 for n in shape_list):
        raise DecodeError(f"{where}: array shape {shape_list!r} is not a list of sizes")
    if not isinstance(data, bytes):
        raise DecodeError(f"{where}: array data must be bytes")
    shape = tuple(shape_list)
    if math.prod(shape) * dtype.itemsize != len(data):
        raise DecodeError(f"{where}: array data of {len(data)} bytes does not fit {shape}")
    try:
        return np.frombuffer(data, dtype=dtype).reshape(shape).copy()
    except (TypeError, ValueError, OverflowError, MemoryError) as exc:
        raise DecodeError(f"{where}: bad array ({type(exc).__name__})") from None


# ---------------------------------------------------------------- scalar checkers
def check_str(v: Any, where: str) -> str:
    if not isinstance(v, str):
        raise DecodeError(f"{where}: expected a string, got {type(v).__name__}")
    return v


def check_int(v: Any, where: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise DecodeError(f"{where}: expected an integer, got {type(v).__name__}")
    if not INT64[0] <= v <= INT64[1]:
        raise DecodeError(f"{where}: integer {v} outside the 64-bit range")
    return v


def check_float(v: Any, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise DecodeError(f"{where}: expected a number, got {type(v).__name__}")
    try:
        return float(v)
    except OverflowError:
        raise DecodeError(f"{where}: number {v} out of range") from None


def check_bool(v: Any, where: str) -> bool:
    if not isinstance(v, bool):
        raise DecodeError(f"{where}: expected true/false, got {type(v).__name__}")
    return v


def check_name(v: Any, where: str) -> str:
    """A worker id: 1..128 of letters, digits, '_', '-', '.' (safe inside a key expression)."""
    if not isinstance(v, str) or not NAME.match(v):
        shown = v if isinstance(v, str) and len(v) <= 40 else type(v).__name__
        raise DecodeError(f"{where}: {shown!r} is not a name (letters, digits, '_', '-', '.')")
    return v


def check_token(v: Any, where: str) -> str:
    if not isinstance(v, str) or len(v) > MAX_TOKEN:
        raise DecodeError(f"{where}: expected a lease token of at most {MAX_TOKEN} characters")
    return v


def check_kind(v: Any, where: str) -> str:
    """A worker's kind: 'kin', 'to' or 'any'."""
    if v not in ("kin", "to", "any"):
        shown = v if isinstance(v, str | int | float | None) else type(v).__name__
        raise DecodeError(f"{where}: expected 'kin', 'to' or 'any', got {shown!r}")
    return v


def check_job_kind(v: Any, where: str) -> str:
    """A job's kind: 'kin', 'to' or 'sim'."""
    if v not in ("kin", "to", "sim"):
        shown = v if isinstance(v, str | int | float | None) else type(v).__name__
        raise DecodeError(f"{where}: expected 'kin', 'to' or 'sim', got {shown!r}")
    return v


def check_short_str(limit: int) -> Callable[[Any, str], str]:
    def inner(v: Any, where: str) -> str:
        if not isinstance(v, str) or len(v) > limit:
            raise DecodeError(f"{where}: expected a string of at most {limit} characters")
        return v

    return inner


def optional(check: Callable[[Any, str], Any]) -> Callable[[Any, str], Any]:
    def inner(v: Any, where: str) -> Any:
        return None if v is None else check(v, where)

    return inner


def check_floats(v: Any, where: str) -> tuple[float, ...]:
    if not isinstance(v, list | tuple):
        raise DecodeError(f"{where}: expected a list of numbers")
    return tuple(check_float(x, f"{where}[{i}]") for i, x in enumerate(v))


def check_str_floats(v: Any, where: str) -> dict[str, float]:
    if not isinstance(v, dict):
        raise DecodeError(f"{where}: expected a map of name -> number")
    return {check_str(k, where): check_float(x, f"{where}.{k}") for k, x in v.items()}


def check_str_bools(v: Any, where: str) -> dict[str, bool]:
    if not isinstance(v, dict):
        raise DecodeError(f"{where}: expected a map of name -> true/false")
    return {check_str(k, where): check_bool(x, f"{where}.{k}") for k, x in v.items()}


def check_configs(v: Any, where: str) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
    if not isinstance(v, list | tuple):
        raise DecodeError(f"{where}: expected a list of [q, object_pose] pairs")
    out = []
    for i, pair in enumerate(v):
        if not isinstance(pair, list | tuple) or len(pair) != 2:
            raise DecodeError(f"{where}[{i}]: expected a [q, object_pose] pair")
        out.append(
            (
                array_from_wire(pair[0], f"{where}[{i}].q"),
                array_from_wire(pair[1], f"{where}[{i}].object_pose"),
            )
        )
    return tuple(out)


def check_arrays(v: Any, where: str) -> dict[str, np.ndarray]:
    if not isinstance(v, dict):
        raise DecodeError(f"{where}: expected a map of name -> array")
    return {check_str(k, where): array_from_wire(a, f"{where}.{k}") for k, a in v.items()}


def check_strs(v: Any, where: str) -> tuple[str, ...]:
    if not isinstance(v, list | tuple):
        raise DecodeError(f"{where}: expected a list of strings")
    return tuple(check_str(x, f"{where}[{i}]") for i, x in enumerate(v))


def check_scalars(v: Any, where: str) -> dict[str, bool | int | float | str]:
    """A map of name -> scalar (solver timings: seconds, counts, a status)."""
    if not isinstance(v, dict):
        raise DecodeError(f"{where}: expected a map of name -> scalar")
    out = {}
    for k, x in v.items():
        check_str(k, where)
        if isinstance(x, str | bool):
            out[k] = x
        elif isinstance(x, int):
            out[k] = check_int(x, f"{where}.{k}")
        else:
            out[k] = check_float(x, f"{where}.{k}")
    return out


# ---------------------------------------------------------------- schemas of dataclasses
def wired(
    check: Callable[[Any, str], Any], encode: Callable[[Any], Any] | None = None, **kw: Any
) -> Any:
    """A dataclass field whose wire checker (and optionally encoder) is ``check``."""
    return dataclasses.field(metadata={"check": check, "encode": encode}, **kw)


def local(**kw: Any) -> Any:
    """A dataclass field that never goes on the wire (it keeps its default on decode)."""
    return dataclasses.field(metadata={"wire": False}, repr=False, **kw)


_SCALARS: dict[Any, Callable[[Any, str], Any]] = {
    bool: check_bool,
    int: check_int,
    float: check_float,
    str: check_str,
}


def _checker(hint: Any) -> Callable[[Any, str], Any] | None:
    if hint in _SCALARS:
        return _SCALARS[hint]
    args = typing.get_args(hint)
    if len(args) == 2 and type(None) in args:
        inner = _checker(next(a for a in args if a is not type(None)))
        return optional(inner) if inner is not None else None
    return None


@functools.cache
def schema(cls: type) -> dict[str, tuple[Callable[[Any, str], Any], Callable[[Any], Any]]]:
    """Field name -> (checker, encoder) of every wire field of the dataclass ``cls``."""
    hints = typing.get_type_hints(cls)
    out = {}
    for f in dataclasses.fields(cls):
        if not f.metadata.get("wire", True):
            continue
        check = f.metadata.get("check") or _checker(hints[f.name])
        if check is None:
            raise TypeError(f"{cls.__name__}.{f.name}: no wire checker for {hints[f.name]}")
        encode = f.metadata.get("encode")
        out[f.name] = (
            check,
            (lambda v, e=encode: to_wire(e(v) if v is not None else v)) if encode else to_wire,
        )
    return out


def body_to_wire(obj: Any) -> dict:
    """A dataclass instance -> the map of its wire fields."""
    return {name: enc(getattr(obj, name)) for name, (_, enc) in schema(type(obj)).items()}


def body_from_wire(cls: type, body: Any, where: str, skip: tuple[str, ...] = ()) -> Any:
    """The map of ``cls``'s wire fields (exactly those, plus ``skip``) -> an instance."""
    if not isinstance(body, dict):
        raise DecodeError(f"{where}: expected a map, got {type(body).__name__}")
    if not all(isinstance(k, str) for k in body):
        raise DecodeError(f"{where}: every field name must be a string")
    fields = schema(cls)
    missing = sorted(fields.keys() - body.keys())
    extra = sorted(body.keys() - fields.keys() - set(skip))
    if missing or extra:
        shown = [e[:40] for e in extra[:5]]
        raise DecodeError(f"{where}: missing fields {missing} / unknown fields {shown}")
    return cls(**{n: check(body[n], f"{where}.{n}") for n, (check, _) in fields.items()})


def check_body(cls: type) -> Callable[[Any, str], Any]:
    """The checker of a field holding a ``cls`` instance (a nested map on the wire)."""

    def inner(v: Any, where: str) -> Any:
        return body_from_wire(cls, v, where)

    return inner


def wire_equality(cls: type) -> type:
    """Class decorator: ``==`` over the wire fields with ``equal`` (numpy-aware), unhashable."""

    def __eq__(self: Any, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return all(equal(getattr(self, n), getattr(other, n)) for n in schema(type(self)))

    cls.__eq__ = __eq__  # type: ignore[method-assign]
    cls.__hash__ = None  # type: ignore[assignment]
    return cls


# ---------------------------------------------------------------- encoding, equality
def to_wire(v: Any) -> Any:
    if dataclasses.is_dataclass(v) and not isinstance(v, type):
        return body_to_wire(v)
    if isinstance(v, np.ndarray):
        return array_to_wire(v)
    if isinstance(v, dict):
        return {k: to_wire(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [to_wire(x) for x in v]
    if isinstance(v, np.generic):
        return v.item()
    return v


def equal(a: Any, b: Any) -> bool:
    """Equality that knows numpy arrays (dtype, shape, values; NaN equals NaN)."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return (
            isinstance(a, np.ndarray)
            and isinstance(b, np.ndarray)
            and a.dtype == b.dtype
            and a.shape == b.shape
            and bool(np.array_equal(a, b, equal_nan=a.dtype.kind in "fc"))
        )
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(equal(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):
        return len(a) == len(b) and all(equal(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b
