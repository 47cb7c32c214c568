"""On-disk cache of compiled CasADi functions (C code → gcc → shared object).

Compiling a large SX function takes seconds to tens of seconds; loading the cached
``.so`` with ``casadi.external`` takes milliseconds. Entries are keyed by a SHA-256
of the function's serialisation, the CasADi version and the compiler flags, so a
changed function never loads a stale binary. Writes are atomic (compile in a ``.build-*``
folder of the cache directory, then ``os.replace``): processes compiling the same
function at once each produce a complete file and the last rename wins. Each gcc holds
a host-wide compiler slot (``slots.py``) and dies with its caller (``compiler.py``).
"""

from __future__ import annotations

import hashlib
import logging
import os
import shutil
import warnings
from pathlib import Path

import casadi as ca

from locoman.common.robot.builds import build_dir, clean_stale_builds
from locoman.common.robot.cachedir import default_cache_dir
from locoman.common.robot.compiler import run_compiler

log = logging.getLogger(__name__)

#: gcc flags; -O1 is the measured sweet spot (-O2/-O3 compile much longer for ~no gain).
CFLAGS = ("-O1", "-fPIC", "-shared")


def cache_key(fn: ca.Function, cflags=CFLAGS) -> str:
    """Hex digest identifying ``fn``'s compiled form."""
    h = hashlib.sha256()
    h.update(fn.serialize().encode())
    h.update(ca.__version__.encode())
    h.update(" ".join(cflags).encode())
    return h.hexdigest()[:24]


def cached_path(fn: ca.Function, cache_dir: str | os.PathLike | None = None) -> Path:
    """Where the shared object of ``fn`` lives (whether or not it exists yet)."""
    d = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    return d / f"{fn.name()}_{cache_key(fn)}.so"


def compiled(fn: ca.Function, cache_dir: str | os.PathLike | None = None) -> ca.Function:
    """Return a compiled equivalent of ``fn``, compiling it only if not yet cached.

    Falls back to ``fn`` itself (with a warning) when no C compiler is found
    (``$CC`` or ``gcc``) or compilation fails.
    """
    so = cached_path(fn, cache_dir)
    if not so.exists():
        cc = shutil.which(os.environ.get("CC", "gcc"))
        if cc is None:
            warnings.warn(
                "no C compiler found: using the interpreted CasADi function",
                RuntimeWarning,
                stacklevel=2,
            )
            return fn
        clean_stale_builds(so.parent)
        tmp = build_dir(so.parent)
        try:
            gen = ca.CodeGenerator(f"{so.stem}.c", {"with_header": False})
            gen.add(fn)
            c_file = gen.generate(str(tmp) + os.sep)
            tmp_so = tmp / so.name
            cmd = [cc, *CFLAGS, c_file, "-o", str(tmp_so), "-lm"]
            proc = run_compiler(cmd)
            if proc.returncode != 0:
                warnings.warn(
                    f"compiling {fn.name()} failed, using the interpreted function: "
                    f"{proc.stderr[-500:]}",
                    RuntimeWarning,
                    stacklevel=2,
                )
                return fn
            os.replace(tmp_so, so)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        log.info("compiled %s -> %s", fn.name(), so)
    return ca.external(fn.name(), str(so))
