"""Benchmark of problem (10): median solve time, iterations, warm vs cold start.

Writes ``bench/results/trajopt.json`` and prints the medians. Each solve is the
two-phase ``solve`` (durations held, then freed); ``phases`` records both.
Warm: the kinematic configurations of problem (8) (the job queue's path). Cold:
every robot configuration is the standing pose (only the box poses from problem (8)).
Per sequence it also reports the physical figures of the last solve (``figures.py``):
the largest palm moment and its excess over the patch's contact wrench cone, the
largest integrated momentum drift of the robot and the box [N, N·m], the final box
and robot speeds, beside the same figures of the pre-change solver recorded in
``bench/results/trajopt_before.json`` (``--record-before FILE.npz NAME`` adds one).
Run: ``.venv/bin/python bench/bench_trajopt.py [--only lift|throw] [--repeats 3]``.
``--compare [--sequence NAME ...]``: see below.

``--compare`` solves every goal sequence of ``SEQUENCES`` (four) with the reference
NLP solver (``BASELINE``: ``nlp_solver = "ipopt"``, monotone barrier) and the default
one (``NEW``: ``"adaptive"`` with its fallback, ``workers/trajopt/nlp_solvers.py``),
alternating baseline / new per repeat so both see the same machine, and prints per
sequence the median solve times, their ratio, iterations (per phase) and the cost per
iteration; it writes ``bench/results/trajopt_compare.json`` (each sequence dated; a run
with ``--sequence`` replaces those and keeps the others).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the sequences live in tests/

from figures import physical_figures  # noqa: E402

from locoman.common.modes import Prefix  # noqa: E402
from locoman.common.robot import load_robot  # noqa: E402
from locoman.common.scenario_files import load_scenario  # noqa: E402
from locoman.workers.kinematic import solve_prefix  # noqa: E402
from locoman.workers.trajopt import build, solve  # noqa: E402
from tests.common.test_modes import LIFT  # noqa: E402
from tests.workers.test_trajopt import THROW  # noqa: E402

OUT = Path(__file__).resolve().parent / "results" / "trajopt.json"
BEFORE = OUT.with_name("trajopt_before.json")
COMPARE = OUT.with_name("trajopt_compare.json")
#: ``[solver.trajopt] nlp_solver`` of the two arms of ``--compare``
BASELINE, NEW = "ipopt", "adaptive"
#: The bench's goal sequences: the S1 lift-and-place, the S2 throw, the S1 lift that
#: grasps and lifts in one mode switch (depth 2, what the search validates most) and the
#: S2 throw that grasps before it lifts (depth 4).
SEQUENCES = {
    "lift_and_place": ("scenario1", LIFT),
    "throw": ("scenario2", THROW),
    "lift_direct": ("scenario1", [LIFT[0], LIFT[2], LIFT[3]]),
    "throw_after_grasp": ("scenario2", [LIFT[0], LIFT[1], *THROW[1:]]),
}


def run(name: str, seq: list[str], repeats: int, cold_repeats: int = 1) -> dict:
    sc = load_scenario(name)
    prefix = Prefix.parse(";".join(seq), sc)
    t0 = time.perf_counter()
    configs = solve_prefix(sc, prefix).configurations
    kin_s = time.perf_counter() - t0
    q0 = load_robot().q_standing
    cold = [(q0.copy(), o) for _, o in configs]
    out = {"kinematic_s": kin_s}
    cases = (("warm", configs, repeats), ("cold", cold, cold_repeats))
    for label, cfg, n in cases:
        if n == 0:
            continue
        times, iters, conv, phases = [], [], [], []
        for _ in range(n):
            t = time.perf_counter()
            problem = build(sc, prefix, cfg)
            build_s = time.perf_counter() - t
            r = solve(problem)
            times.append(r.solve_time_s)
            iters.append(r.iterations)
            conv.append(r.converged)
            phases.append(r.phases())
        out[label] = {
            "median_solve_s": statistics.median(times),
            "solve_s": times,
            "median_iterations": statistics.median(iters),
            "phases": phases,
            "iterations": iters,
            "converged": conv,
            "status": r.status,
            "j_res": r.j_res,
            "problem_build_s": build_s,
            "valid": r.valid,
            "failures": r.failures,
            "durations": r.durations,
            "timings": {k: v for k, v in r.timings.items() if k != "cache_hit"},
            "figures": physical_figures(r.trajectory) if r.trajectory else None,
        }
    return out


def compare(names: list[str], repeats: int) -> dict:
    """Baseline and new settings on the same sequences and warm starts, interleaved."""
    out = {}
    for seq in names:
        name, steps = SEQUENCES[seq]
        sc = load_scenario(name)
        prefix = Prefix.parse(";".join(steps), sc)
        configs = solve_prefix(sc, prefix).configurations
        runs = {"baseline": [], "new": []}
        for _ in range(repeats):
            for label, solver in (("baseline", BASELINE), ("new", NEW)):
                r = solve(build(sc, prefix, configs), nlp_solver=solver)
                runs[label].append(
                    {
                        "solve_s": r.solve_time_s,
                        "iterations": r.iterations,
                        "converged": r.converged,
                        "solver": r.solver,
                        "status": r.status,
                        "phase1_iterations": r.timings.get("phase1_iterations"),
                        "phase2_iterations": r.timings.get("phase2_iterations"),
                        "phase1_s": r.timings.get("phase1_s"),
                        "phase2_s": r.timings.get("phase2_s"),
                    }
                )
                print(f"  {seq} {label}: {r.solve_time_s:.1f} s, {r.iterations} it", flush=True)
        summary = {}
        for label, rs in runs.items():
            t = statistics.median(x["solve_s"] for x in rs)
            it = statistics.median(x["iterations"] for x in rs)
            summary[label] = {
                "median_solve_s": t,
                "median_iterations": it,
                "s_per_iteration": statistics.median(x["solve_s"] / x["iterations"] for x in rs),
                "median_phase_iterations": [
                    statistics.median(x[k] or 0 for x in rs)
                    for k in ("phase1_iterations", "phase2_iterations")
                ],
                "converged_valid": sum(x["converged"] for x in rs) / len(rs),
                "runs": rs,
            }
        summary["ratio"] = summary["baseline"]["median_solve_s"] / summary["new"]["median_solve_s"]
        summary["measured"] = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
        out[seq] = summary
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--compare", action="store_true", help="baseline vs new settings, side by side")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--only", choices=("lift", "throw"), default=None)
    ap.add_argument(
        "--sequence",
        action="append",
        choices=tuple(SEQUENCES),
        help="with --compare: only this goal sequence (repeatable; default: all four)",
    )
    ap.add_argument(
        "--cold-repeats", type=int, default=1, help="solves from the standing pose (0: skip)"
    )
    ap.add_argument(
        "--record-before",
        nargs=2,
        metavar=("FILE", "NAME"),
        help="store FILE.npz's figures as NAME's 'before' and exit",
    )
    args = ap.parse_args()
    before = json.loads(BEFORE.read_text()) if BEFORE.exists() else {}
    if args.record_before:
        from locoman.common.trajectory import Trajectory

        path, name = args.record_before
        before[name] = physical_figures(Trajectory.load(path))
        BEFORE.write_text(json.dumps(before, indent=2))
        return
    if args.compare:
        names = [n for n in SEQUENCES if args.only is None or n.startswith(args.only)]
        names = [n for n in names if not args.sequence or n in args.sequence]
        res = {
            "baseline_solver": BASELINE,
            "new_solver": NEW,
            **compare(names, args.repeats),
        }
        COMPARE.parent.mkdir(parents=True, exist_ok=True)
        # a run of some sequences replaces theirs and keeps the others (each is dated)
        old = json.loads(COMPARE.read_text()) if COMPARE.exists() else {}
        if (old.get("baseline_solver"), old.get("new_solver")) == (BASELINE, NEW):
            res = {**old, **res}
        COMPARE.write_text(json.dumps(res, indent=2))
        for seq in names:
            r = res[seq]
            b, n = r["baseline"], r["new"]
            print(
                f"{seq:17s} baseline {b['median_solve_s']:6.1f} s {b['median_iterations']:4.0f} it "
                f"{b['median_phase_iterations']} "
                f"{b['s_per_iteration']:.3f} s/it ok {b['converged_valid']:.0%} | new "
                f"{n['median_solve_s']:6.1f} s {n['median_iterations']:4.0f} it "
                f"{n['median_phase_iterations']} "
                f"{n['s_per_iteration']:.3f} s/it ok {n['converged_valid']:.0%} "
                f"| ratio {r['ratio']:.2f}x"
            )
        return
    res = {}
    if args.only in (None, "lift"):
        res["lift_and_place"] = run("scenario1", LIFT, args.repeats, args.cold_repeats)
    if args.only in (None, "throw"):
        res["throw"] = run("scenario2", THROW, args.repeats, args.cold_repeats)
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(res, indent=2))
    for seq, r in res.items():
        for label in ("warm", "cold"):
            if label in r:
                c = r[label]
                print(
                    f"{seq:15s} {label}: median solve {c['median_solve_s']:.1f} s, median "
                    f"{c['median_iterations']:.0f} iterations, converged {c['converged']}, "
                    f"T = {[round(t, 3) for t in c['durations']]} s"
                )
        after, old = (r.get("warm") or {}).get("figures") or {}, before.get(seq, {})
        for key in after:
            print(f"    {key:28s} before {_fmt(old.get(key))}  after {_fmt(after[key])}")


def _fmt(v) -> str:
    return f"{v:10.4g}" if isinstance(v, float | int) else f"{v!s:>10}"


if __name__ == "__main__":
    main()
