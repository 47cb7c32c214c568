"""Time the symbolic G1 model: CasADi (interpreted and compiled) vs pinocchio.

Run: ``.venv/bin/python bench/bench_model.py [--repeat N]``. Prints a table of median
times per evaluation [µs] and writes ``bench/results/model.json``. Compiled functions
go through ``common.robot.cache`` (first run compiles; later runs load the cache).
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from locoman.common.robot import (  # noqa: E402
    CollisionModel,
    SymbolicModel,
    collision_pairs,
    compiled,
    load_robot,
)
from locoman.common.robot.cache import cached_path  # noqa: E402


def median_us(fn, repeat: int) -> float:
    """Median wall time of ``fn()`` [µs] over ``repeat`` batches of 20 calls."""
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(20):
            fn()
        times.append((time.perf_counter() - t0) / 20)
    return float(np.median(times) * 1e6)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=30)
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "model.json"))
    args = ap.parse_args()

    robot = load_robot()
    m, d = robot.model, robot.model.createData()
    t0 = time.perf_counter()
    sym = SymbolicModel(m)
    fk = sym.frame_placement("left_palm")
    hg = sym.centroidal_momentum()
    rnea = sym.rnea()
    build_s = time.perf_counter() - t0
    pairs = collision_pairs()
    t0 = time.perf_counter()
    coll = CollisionModel(sym).distance_function(pairs)
    coll_build_s = time.perf_counter() - t0

    rng = np.random.default_rng(0)
    q = pin.randomConfiguration(m)
    q[:3] = [0, 0, 0.8]
    v, a = rng.normal(size=m.nv), rng.normal(size=m.nv)
    scene = (np.r_[0.4, 0, 0.3, 0, 0, 0, 1], [0.15, 0.2, 0.15], [0.9, 0, 0.4], [0.3, 0.5, 0.4])
    fid = m.getFrameId("left_palm")

    def pin_fk():
        pin.forwardKinematics(m, d, q)
        return pin.updateFramePlacement(m, d, fid)

    cases = {
        "fk_left_palm": (fk, (q,), pin_fk),
        "centroidal_momentum": (hg, (q, v), lambda: pin.computeCentroidalMomentum(m, d, q, v)),
        "rnea": (rnea, (q, v, a), lambda: pin.rnea(m, d, q, v, a)),
        f"collision_{len(pairs)}_pairs": (coll, (q, *scene), None),
    }
    rows = {}
    for name, (fn, fargs, ref) in cases.items():
        so = cached_path(fn)
        had = so.exists()
        t0 = time.perf_counter()
        cfn = compiled(fn)
        compile_s = time.perf_counter() - t0
        rows[name] = {
            "casadi_interpreted_us": median_us(lambda fn=fn, fargs=fargs: fn(*fargs), args.repeat),
            "casadi_compiled_us": median_us(lambda c=cfn, fargs=fargs: c(*fargs), args.repeat),
            "pinocchio_us": median_us(ref, args.repeat) if ref else None,
            "compile_or_load_s": compile_s,
            "was_cached": had,
        }
    # a fresh process loading the cached rnea
    code = (
        "import time;t=time.perf_counter();import casadi as ca;"
        f"f=ca.external('rnea',{str(cached_path(rnea))!r});print(time.perf_counter()-t)"
    )
    load_s = float(
        subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, check=True
        ).stdout
    )

    print(
        f"build SymbolicModel fk+hg+rnea: {build_s * 1e3:.0f} ms; "
        f"collision function ({len(pairs)} pairs): {coll_build_s * 1e3:.0f} ms"
    )
    print(f"second-process load of cached rnea .so (incl. import casadi): {load_s * 1e3:.0f} ms")
    hdr = f"{'function':28s} {'interp µs':>10s} {'compiled µs':>12s} {'pinocchio µs':>13s}"
    print(hdr)
    print("-" * len(hdr))
    for name, r in rows.items():
        p = f"{r['pinocchio_us']:13.1f}" if r["pinocchio_us"] is not None else f"{'-':>13s}"
        print(f"{name:28s} {r['casadi_interpreted_us']:10.1f} {r['casadi_compiled_us']:12.1f} {p}")
    out = {
        "machine": platform.processor() or platform.machine(),
        "casadi": ca.__version__,
        "pinocchio": pin.__version__,
        "build_s": build_s,
        "collision_build_s": coll_build_s,
        "cached_load_second_process_s": load_s,
        "functions": rows,
    }
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=2))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
