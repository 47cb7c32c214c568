"""Derivatives of the pieces of problem (10), compiled once and cached on disk.

For every piece ``g(z, params)`` (z = its variable inputs stacked) we build three SX
functions: ``g``, the nonzeros of ``∂g/∂z`` and the lower-triangle nonzeros of
``∇²_z (λᵀ g)``, together with their local sparsity triplets. They depend on the
scenario *structure* only (robot, interfaces, allowed contacts), never on K, the
box or table sizes, so one compiled set serves every job. Functions are compiled
with gcc through :func:`common.robot.cache.compiled` (two in parallel), one process
at a time (``compile_lock``: a worker that finds another compiling waits for its
shared objects instead of compiling the same functions on the other core); a second
process finds the shared objects and a ``.npz`` of sparsity triplets under
``default_cache_dir()`` and skips both the symbolic differentiation and gcc.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import logging
import os
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from locoman.common.robot.cache import CFLAGS, compiled, default_cache_dir
from locoman.workers.trajopt.pieces.base import Piece

log = logging.getLogger(__name__)


@dataclass
class PieceFns:
    """A piece with its (possibly compiled) value, Jacobian and Hessian functions."""

    piece: Piece
    g: ca.Function
    jac: ca.Function  # (*vars, *params) -> nnz_J
    hess: ca.Function  # (*vars, *params, lam) -> nnz_H (lower triangle)
    jac_rc: np.ndarray  # (2, nnz_J): local row, col
    hess_rc: np.ndarray  # (2, nnz_H): local row ≥ col
    sizes: tuple[int, ...]  # sizes of the variable inputs
    rows: int


@contextlib.contextmanager
def compile_lock(cache_dir: str | os.PathLike):
    """Hold an exclusive ``flock`` on ``cache_dir``/.compile.lock while compiling, so
    processes that miss the same entries compile them once: the others wait, then find
    the shared objects. The kernel drops the lock when its holder exits, however it
    exits, so a dead holder never blocks anyone."""
    path = Path(cache_dir) / ".compile.lock"
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def piece_key(piece: Piece) -> str:
    h = hashlib.sha256(piece.fn.serialize().encode())
    h.update(ca.__version__.encode())
    h.update(" ".join(CFLAGS).encode())
    return h.hexdigest()[:20]


def _derive(piece: Piece):
    f = piece.fn
    syms = [ca.SX.sym(f.name_in(i), f.sparsity_in(i)) for i in range(f.n_in())]
    nvar = len(piece.vars)
    z = ca.vertcat(*syms[:nvar])
    g = f(*syms)
    lam = ca.SX.sym("lam", g.shape[0])
    J = ca.jacobian(g, z)
    H = ca.tril(ca.hessian(ca.dot(lam, g), z)[0])
    jr, jc = J.sparsity().get_triplet()
    hr, hc = H.sparsity().get_triplet()
    name = f.name()
    jac = ca.Function(f"{name}_jac", syms, [ca.vertcat(*J.nonzeros())], {"cse": True})
    hess = ca.Function(f"{name}_hess", [*syms, lam], [ca.vertcat(*H.nonzeros())], {"cse": True})
    return jac, hess, np.array([jr, jc]), np.array([hr, hc])


def piece_functions(
    pieces: list[Piece], compile_: bool = True, cache_dir: str | os.PathLike | None = None
) -> tuple[list[PieceFns], dict]:
    """Value/Jacobian/Hessian functions of every piece; timings [s] of derive / compile."""
    d = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    d.mkdir(parents=True, exist_ok=True)
    timing = {"derive_s": 0.0, "compile_s": 0.0, "load_s": 0.0, "cache_hit": True}
    out: list[PieceFns | None] = [None] * len(pieces)
    todo = []
    for n, pc in enumerate(pieces):
        key = piece_key(pc)
        meta = d / f"to_{pc.name}_{key}.npz"
        sos = [d / f"{pc.fn.name()}{suffix}_{key}.so" for suffix in ("", "_jac", "_hess")]
        sizes = tuple(pc.fn.size1_in(i) for i in range(len(pc.vars)))
        rows = pc.fn.size1_out(0)
        if compile_ and meta.exists() and all(s.exists() for s in sos):
            t = time.perf_counter()
            m = np.load(meta)
            fns = [
                ca.external(f"{pc.fn.name()}{sfx}", str(s))
                for sfx, s in zip(("", "_jac", "_hess"), sos, strict=True)
            ]
            out[n] = PieceFns(pc, *fns, m["jac_rc"], m["hess_rc"], sizes, rows)
            timing["load_s"] += time.perf_counter() - t
            continue
        timing["cache_hit"] = False
        t = time.perf_counter()
        jac, hess, jrc, hrc = _derive(pc)
        timing["derive_s"] += time.perf_counter() - t
        out[n] = PieceFns(pc, pc.fn, jac, hess, jrc, hrc, sizes, rows)
        todo.append((n, key, meta, sos))
    if compile_ and todo:
        t = time.perf_counter()
        jobs = []
        with compile_lock(d), ThreadPoolExecutor(max_workers=2) as pool:
            for n, key, _meta, sos in todo:
                pf = out[n]
                for fn, so in zip((pf.g, pf.jac, pf.hess), sos, strict=True):
                    jobs.append((n, fn, so, pool.submit(_compile_as, fn, key, so, d)))
        for _n, _fn, _so, fut in jobs:
            fut.result()
        for n, _key, meta, sos in todo:
            pf = out[n]
            pf.g, pf.jac, pf.hess = (
                ca.external(f.name(), str(s)) if s.exists() else f
                for f, s in zip((pf.g, pf.jac, pf.hess), sos, strict=True)
            )
            if not all(s.exists() for s in sos):
                continue
            tmp = meta.with_suffix(f".{os.getpid()}.tmp.npz")
            np.savez(tmp, jac_rc=pf.jac_rc, hess_rc=pf.hess_rc)
            os.replace(tmp, meta)
        timing["compile_s"] = time.perf_counter() - t
    return out, timing


def _compile_as(fn: ca.Function, key: str, so: Path, d: Path) -> None:
    """Compile ``fn`` with the shared cache helper and link it under our cheap key."""
    if so.exists():
        return
    ext = compiled(fn, d)  # cached under a hash of the serialisation
    del ext
    from locoman.common.robot.cache import cached_path

    src = cached_path(fn, d)
    if src.exists():
        tmp = so.with_suffix(f".{os.getpid()}.tmp")
        try:
            os.link(src, tmp)
        except OSError:
            import shutil

            shutil.copyfile(src, tmp)
        os.replace(tmp, so)
