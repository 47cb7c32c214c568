"""Helpers shared by the Typer faces: the one error path, JSON output.

``guarded`` is the single guard of every command: a ``LocomanError``, a database error,
a file-system error (``OSError``) or a value error becomes one line on stderr and exit
code 2 (no traceback); a closed stdout (``locoman solutions 1 | head``) is not an error:
it goes up to Typer, which ends the process quietly with exit code 1. ``emit_json``
renders the whole document before writing a byte, so a value that cannot be encoded
never leaves half a document on stdout; binary values (blobs) become
``{"bytes": n, "sha256": hex}``, or ``{"bytes": n, "base64": ...}`` with ``blobs=True``.
``render_rows`` prints a query's rows as an aligned table, CSV or TSV.
"""

from __future__ import annotations

import base64
import csv
import functools
import hashlib
import io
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


ROW_FORMATS = ("table", "tsv", "csv", "json")
#: a table cell longer than this is cut with … (tsv, csv and json keep every character)
TABLE_CELL_CHARS = 60


def _blob_cell(value: bytes | bytearray | memoryview) -> str:
    b = blob_json(value)
    return f"<blob {b['bytes']} bytes sha256:{b['sha256'][:16]}>"


def _cell(value: Any, table: bool) -> str:
    if value is None:
        return ""
    if isinstance(value, bytes | bytearray | memoryview):
        return _blob_cell(value)
    if table and isinstance(value, float):
        return format(value, ".4g")
    text = str(value)
    if table:
        text = " ".join(text.split())
        if len(text) > TABLE_CELL_CHARS:
            text = text[: TABLE_CELL_CHARS - 1] + "…"
    return text


def render_rows(columns: list[str], rows: list[tuple], fmt: str, blobs: bool = False) -> str:
    """Rows under their column names as ``fmt`` (``ROW_FORMATS``): ``table`` aligns the
    columns under a header rule, numbers to the right, floats to 4 significant digits,
    cells cut at ``TABLE_CELL_CHARS``; ``tsv`` and ``csv`` hold every value in full;
    ``json`` a list of objects (blobs as size + sha256, or base64 with ``blobs``). Blobs
    are ``<blob N bytes sha256:…>`` in the text formats, NULL an empty cell."""
    if fmt == "json":
        payload = [dict(zip(columns, r, strict=True)) for r in rows]
        return json.dumps(payload, indent=2, default=_encoder(blobs))
    if fmt == "csv":
        buf = io.StringIO()
        out = csv.writer(buf, lineterminator="\n")
        out.writerow(columns)
        out.writerows([_cell(v, False) for v in r] for r in rows)
        return buf.getvalue().rstrip("\n")
    if fmt == "tsv":
        lines = ["\t".join(columns), *("\t".join(_cell(v, False) for v in r) for r in rows)]
        return "\n".join(lines)
    if fmt != "table":
        raise LocomanError(f"--format: {fmt!r}; valid: {', '.join(ROW_FORMATS)}")
    cells = [[_cell(v, True) for v in r] for r in rows]
    widths = [max([len(c), *(len(r[k]) for r in cells)]) for k, c in enumerate(columns)]
    numeric = [
        bool(rows) and all(isinstance(r[k], int | float) or r[k] is None for r in rows)
        for k in range(len(columns))
    ]

    def line(values: list[str]) -> str:
        parts = [
            v.rjust(w) if num else v.ljust(w)
            for v, w, num in zip(values, widths, numeric, strict=True)
        ]
        return "  ".join(parts).rstrip()

    rule = "  ".join("-" * w for w in widths)
    return "\n".join([line(list(columns)), rule, *(line(r) for r in cells)])
