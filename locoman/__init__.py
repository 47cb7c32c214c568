"""locoman: discover how a humanoid moves an object, by MCTS over contact-mode sequences.

``import locoman`` is cheap: the API's functions (``locoman.api``) load their solvers,
database and viewer on first use. See docs/python.md for a worked example.
"""

from __future__ import annotations

from importlib import import_module
from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("locoman")
except PackageNotFoundError:  # a source tree that is not installed
    __version__ = "0+unknown"

__all__ = [
    "Database",
    "Solution",
    "check_scenario",
    "load_scenario",
    "open_database",
    "search",
    "show",
    "simulate",
    "solve",
    "validate",
]


def __getattr__(name: str):
    if name in __all__:
        value = getattr(import_module("locoman.api"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'locoman' has no attribute {name!r}")
