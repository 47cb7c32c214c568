"""What a stage-wise solver would buy: IPOPT+MUMPS vs fatrop per iteration on one OCP.

A synthetic optimal control problem with problem (10)'s sizes per knot (lift-and-place,
K = 3 stages of 8 knots: N = 24 intervals; state nx = 90, control nu = 75, 40 path
equalities and 190 path inequalities per knot, dense Jacobian blocks as RNEA's) is
solved by IPOPT with MUMPS (the general sparse KKT solve the trajectory optimisation
uses) and by fatrop (generalised Riccati recursion over the stages, in CasADi 3.8). Both
get the same SX NLP; the bench reports each solver's time per iteration *without*
function evaluations (CasADi's ``t_wall_total`` minus its ``t_wall_nlp_*``), i.e. the
KKT factorisations, back-solves and the interior-point bookkeeping.

It bounds what a stage-wise rewrite of problem (10) (explicit x_{k+1} = F(x_k, u_k),
every coupling row written on one stage) can gain per iteration; the number of
iterations is a separate matter. Writes ``bench/results/kkt.json``.
Run: ``.venv/bin/python bench/bench_kkt.py [--repeats 3]`` (~5 min, most of it CasADi
building the two solvers).
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from locoman.workers.runtime import configure_solver_process  # noqa: E402

OUT = Path(__file__).resolve().parent / "results" / "kkt.json"
SIZES = {"N": 24, "nx": 90, "nu": 75, "n_eq": 40, "n_ineq": 190}


def ocp(rng: np.random.Generator, N: int, nx: int, nu: int, n_eq: int, n_ineq: int):
    """(nlp, lbg, ubg, stage sizes) of a random OCP laid out stage by stage:
    x = [x_0, u_0, x_1, u_1, …, x_N, u_N], g = [x_1 − F(x_0, u_0); path_0; …; path_N].

    Jacobian blocks dense (random linear maps), nonlinear terms elementwise so the SX
    Hessian stays cheap to build (the KKT's fill comes from the Jacobian blocks)."""
    nz = nx + nu
    A = rng.normal(size=(nx, nx)) / np.sqrt(nx) * 0.5
    B = rng.normal(size=(nx, nu)) / np.sqrt(nu)
    E = rng.normal(size=(n_eq, nz)) / np.sqrt(nz)
    G = rng.normal(size=(n_ineq, nz)) / np.sqrt(nz)
    pick = np.arange(n_ineq) % nz
    X = [ca.SX.sym(f"x{k}", nx) for k in range(N + 1)]
    U = [ca.SX.sym(f"u{k}", nu) for k in range(N + 1)]
    x_init = rng.normal(size=nx) * 0.3
    g, lbg, ubg, f = [], [], [], 0
    for k in range(N + 1):
        z = ca.vertcat(X[k], U[k])
        if k < N:
            F = X[k] + 0.05 * (ca.mtimes(ca.DM(A), X[k]) + ca.mtimes(ca.DM(B), U[k]))
            g.append(X[k + 1] - F - 0.015 * ca.sin(X[k]))
            lbg += [0.0] * nx
            ubg += [0.0] * nx
        if k == 0:
            g.append(X[0] - x_init)
            lbg += [0.0] * nx
            ubg += [0.0] * nx
        g.append(ca.mtimes(ca.DM(E), z) + 0.1 * ca.sin(z[:n_eq]))
        g.append(ca.mtimes(ca.DM(G), z) + 0.05 * z[pick.tolist()] ** 2)
        lbg += [0.0] * n_eq + [-1.0] * n_ineq
        ubg += [0.0] * n_eq + [1.0] * n_ineq
        f += ca.sumsqr(X[k]) + 0.1 * ca.sumsqr(U[k])
    w = ca.vertcat(*[v for k in range(N + 1) for v in (X[k], U[k])])
    ng = [nx + n_eq + n_ineq] + [n_eq + n_ineq] * N
    return {"x": w, "f": f, "g": ca.vertcat(*g)}, lbg, ubg, ng


def make_solver(plugin: str, nlp, ng, max_iter: int) -> ca.Function:
    N, nx, nu = SIZES["N"], SIZES["nx"], SIZES["nu"]
    common = {"print_time": False}
    if plugin == "ipopt":
        opts = {
            **common,
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "ipopt.max_iter": max_iter,
        }
    else:
        opts = {
            **common,
            "structure_detection": "manual",
            "N": N,
            "nx": [nx] * (N + 1),
            "nu": [nu] * (N + 1),
            "ng": ng,
            "fatrop.print_level": 0,
            "fatrop.max_iter": max_iter,
        }
    return ca.nlpsol(plugin, plugin, nlp, opts)


def solve_once(solver: ca.Function, lbg, ubg) -> dict:
    t = time.perf_counter()
    solver(x0=0, lbg=lbg, ubg=ubg)
    wall = time.perf_counter() - t
    st = solver.stats()
    evals = sum(v for k, v in st.items() if k.startswith("t_wall_nlp_"))
    iters = int(st.get("iter_count", st.get("fatrop", {}).get("iterations_count", 0)))
    return {
        "wall_s": wall,
        "iterations": iters,
        "function_evaluations_s": evals,
        "solver_s_per_iteration": (wall - evals) / max(iters, 1),
        "success": bool(st.get("success", False)),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--max-iter", type=int, default=15)
    args = ap.parse_args()
    configure_solver_process()
    nlp, lbg, ubg, ng = ocp(np.random.default_rng(0), **SIZES)
    runs = {"ipopt": [], "fatrop": []}
    solvers = {p: make_solver(p, nlp, ng, args.max_iter) for p in runs}  # ~2 min each
    for _ in range(args.repeats):
        for plugin in runs:
            r = solve_once(solvers[plugin], lbg, ubg)
            runs[plugin].append(r)
            print(
                f"  {plugin}: {r['iterations']} it, {r['solver_s_per_iteration'] * 1e3:.1f} ms/it "
                f"without function evaluations",
                flush=True,
            )
    med = {p: statistics.median(r["solver_s_per_iteration"] for r in rs) for p, rs in runs.items()}
    out = {
        "sizes": SIZES,
        "cpu": platform.processor() or platform.machine(),
        "median_solver_s_per_iteration": med,
        "ratio_ipopt_over_fatrop": med["ipopt"] / med["fatrop"],
        "runs": runs,
    }
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(out, indent=2))
    print(
        f"median per iteration without function evaluations: IPOPT+MUMPS "
        f"{med['ipopt'] * 1e3:.1f} ms, fatrop {med['fatrop'] * 1e3:.1f} ms "
        f"({out['ratio_ipopt_over_fatrop']:.2f}x)"
    )


if __name__ == "__main__":
    main()
