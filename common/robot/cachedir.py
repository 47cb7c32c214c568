"""Where the compiled-function cache lives (``$LOCOMAN_CACHE_DIR`` or ~/.cache)."""

from __future__ import annotations

import os
from pathlib import Path


def default_cache_dir() -> Path:
    """``$LOCOMAN_CACHE_DIR`` or ``~/.cache/locoman/casadi``."""
    env = os.environ.get("LOCOMAN_CACHE_DIR")
    return Path(env) if env else Path.home() / ".cache" / "locoman" / "casadi"
