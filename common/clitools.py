"""Helpers shared by the Typer faces: the one error path, JSON output.

``guarded`` is the single guard of every command: a ``LocomanError``, a database error,
a file-system error (``OSError``) or a value error becomes one line on stderr and exit
code 2 (no traceback); a closed stdout (``locoman solutions 1 | head``) is not an error:
it goes up to Typer, which ends the process quietly with exit code 1. ``emit_json``
renders the whole document before writing a byte, so a value that cannot be encoded
never leaves half a document on stdout; binary values (blobs) become
``{"bytes": n, "sha256": hex}``, or ``{"bytes": n, "base64": ...}`` with ``blobs=True``.
"""

from __future__ import annotations

import base64
import functools
import hashlib
import json
import sys
from collections.abc import Callable
from typing import Any

import typer

from locoman.common.errors import LocomanError

USAGE_EXIT = 2


def one_line(exc: BaseException) -> str:
    """The message of an error we expect, in one line (database, file system, values)."""
    if isinstance(exc, LocomanError):
        text = str(exc)
    elif type(exc).__module__.startswith("sqlalchemy"):  # no sqlalchemy import in common
        orig = getattr(exc, "orig", None)
        text = f"database error: {orig if orig is not None else exc}"
    elif isinstance(exc, OSError):
        where = f"{exc.filename}: " if exc.filename else ""
        text = f"{where}{exc.strerror or type(exc).__name__}"
    else:
        text = f"{type(exc).__name__}: {exc}"
    lines = [line.strip() for line in text.strip().splitlines() if line.strip()]
    return lines[0] if lines else type(exc).__name__


def expected(exc: BaseException) -> bool:
    """Errors the guard turns into one line; anything else is a bug and keeps its traceback."""
    return isinstance(exc, LocomanError | OSError | ValueError | OverflowError) or (
        type(exc).__module__.startswith("sqlalchemy") and isinstance(exc, Exception)
    )


def guarded(fn: Callable[..., Any]) -> Callable[..., Any]:
    """Turn an expected error raised by a command into one stderr line and exit code 2."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except BrokenPipeError:  # the reader left (``| head``): Typer ends quietly, exit 1
            raise
        except Exception as exc:
            if not expected(exc):
                raise
            typer.echo(f"error: {one_line(exc)}", err=True)
            raise typer.Exit(USAGE_EXIT) from None

    return wrapper


def emit_json(payload: Any, blobs: bool = False) -> None:
    """Print one JSON document on stdout (what ``--json`` promises to scripts)."""
    text = json.dumps(payload, indent=2, sort_keys=False, default=_encoder(blobs))
    sys.stdout.write(text + "\n")
    sys.stdout.flush()


def blob_json(value: bytes | bytearray | memoryview, full: bool = False) -> dict:
    """A blob as JSON: its size and sha256, or its size and base64 text with ``full``."""
    data = bytes(value)
    if full:
        return {"bytes": len(data), "base64": base64.b64encode(data).decode("ascii")}
    return {"bytes": len(data), "sha256": hashlib.sha256(data).hexdigest()}


def _encoder(blobs: bool) -> Callable[[Any], Any]:
    def default(value: Any) -> Any:
        if isinstance(value, bytes | bytearray | memoryview):
            return blob_json(value, blobs)
        if hasattr(value, "tolist"):
            return value.tolist()
        raise TypeError(f"not JSON serialisable: {type(value).__name__}")

    return default
