"""Snapshot of problem (10)'s numbers for a few sequences, to compare two versions exactly.

``python -m tests.workers.trajopt_snapshot dump DIR`` writes one ``.npz`` per sequence:
lbx, ubx, lbg, ubg, p, x0, g and f at x0 and at a seeded nearby point, the nonzeros of
the assembled Jacobian and Hessian of the Lagrangian there with their sparsity, the
row layout (piece, instance kind, blocks, offsets) and each piece's serialisation key.
``... compare DIR`` rebuilds them and checks every array with ``np.array_equal``.

The warm start comes from c_init repeated (no problem (8) solve) and the functions are
not compiled, so a snapshot takes seconds and no gcc.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from locoman.common.modes import Prefix
from locoman.common.scenario_files import load_scenario
from tests.common.test_families import ONE_LEFT, PUSH
from tests.common.test_modes import LIFT
from tests.workers.test_trajopt import STEP_DOWN, THROW

CASES = {
    "lift": ("scenario1", LIFT),
    "throw": ("scenario2", THROW),
    "one_left": ("scenario1", ONE_LEFT),
    "step_down": ("scenario2", STEP_DOWN),
    "push": ("scenario1", PUSH),
}


def _dense_nz(m) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    import casadi as ca

    m = ca.DM(m)
    r, c = m.sparsity().get_triplet()
    return np.array(r), np.array(c), np.array(m.nonzeros())


def snapshot(scenario_name: str, modes: list[str]) -> dict[str, np.ndarray]:
    from locoman.common.initial_state import initial_configuration
    from locoman.workers.trajopt import build
    from locoman.workers.trajopt.derivatives import piece_key

    sc = load_scenario(scenario_name)
    prefix = Prefix.parse(";".join(modes), sc)
    configs = [initial_configuration(sc)] * (prefix.depth + 1)
    problem = build(sc, prefix, configs, compile_=False)
    tr, b = problem.transcription, problem.bounds
    rng = np.random.default_rng(7)
    xr = b.x0 + 1e-3 * rng.standard_normal(tr.nvar)
    lam = rng.standard_normal(tr.ng)
    out = {k: getattr(b, k) for k in ("lbx", "ubx", "lbg", "ubg", "p", "x0")}
    for tag, x in (("x0", b.x0), ("xr", xr)):
        f, g = tr.residual(x, b.p)
        out[f"f_{tag}"], out[f"g_{tag}"] = np.array(f).ravel(), np.array(g).ravel()
    g, J = tr.nlp["jac_g"](xr, b.p)
    out["jac_r"], out["jac_c"], out["jac_v"] = _dense_nz(J)
    H = tr.nlp["hess_lag"](xr, b.p, 0.7, lam)
    out["hess_r"], out["hess_c"], out["hess_v"] = _dense_nz(H)
    f, grad = tr.nlp["options"]["grad_f"](xr, b.p)
    out["grad_f"] = np.array(grad).ravel()
    layout = [
        [f.piece.name, f.piece.over, list(f.piece.vars), list(f.piece.params),
         {k: list(v) for k, v in f.piece.rows.items()}, tr.row_offset.get(f.piece.name)]
        for f in tr.fns
    ]  # fmt: skip
    keys = [piece_key(f.piece) for f in tr.fns]
    out["layout"] = np.array(json.dumps(layout))
    out["keys"] = np.array(json.dumps(keys))
    out["sizes"] = np.array([tr.nvar, tr.ng, tr.npar])
    return out


def _equal(a: np.ndarray, b: np.ndarray) -> bool:
    return np.array_equal(a, b, equal_nan=a.dtype.kind == "f" and b.dtype.kind == "f")


def main(argv: list[str]) -> int:
    cmd, d = argv[0], Path(argv[1])
    d.mkdir(parents=True, exist_ok=True)
    bad = 0
    for name, (scenario, modes) in CASES.items():
        snap = snapshot(scenario, modes)
        path = d / f"{name}.npz"
        if cmd == "dump":
            np.savez(path, **snap)
            print(f"{name}: wrote {path} (ng={snap['sizes'][1]}, nvar={snap['sizes'][0]})")
            continue
        ref = np.load(path)
        diff = sorted(set(ref.files) ^ set(snap))
        diff += [k for k in ref.files if k in snap and not _equal(ref[k], snap[k])]
        print(f"{name}: {'identical' if not diff else 'DIFFERENT: ' + ', '.join(diff)}")
        bad += bool(diff)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
