"""Helpers shared by the Typer faces: one-line errors with exit code 2, JSON output."""

from __future__ import annotations

import functools
import json
import sys
from collections.abc import Callable
from typing import Any

import typer

from common.errors import LocomanError

USAGE_EXIT = 2


def guarded(fn: Callable[..., Any]) -> Callable[..., Any]:
    """Turn a ``LocomanError`` raised by a command into one stderr line and exit code 2."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except LocomanError as exc:
            typer.echo(f"error: {exc}", err=True)
            raise typer.Exit(USAGE_EXIT) from None

    return wrapper


def emit_json(payload: Any) -> None:
    """Print one JSON document on stdout (what ``--json`` promises to scripts)."""
    json.dump(payload, sys.stdout, indent=2, sort_keys=False, default=_default)
    sys.stdout.write("\n")


def _default(value: Any) -> Any:
    if hasattr(value, "tolist"):
        return value.tolist()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")
