"""Benchmark of problem (10): median solve time, iterations, warm vs cold start.

Writes ``bench/results/trajopt.json``. Warm: the kinematic configurations of problem
(8) (the job queue's path). Cold: every robot configuration is the standing pose
(only the box poses come from problem (8)). Run: ``.venv/bin/python bench/bench_trajopt.py``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

from common.modes import Prefix
from common.robot import load_robot
from common.scenario import load_scenario
from tests.common.test_modes import LIFT
from tests.workers.test_trajopt import THROW
from workers.kinematic import solve_prefix
from workers.trajopt import build, solve

OUT = Path(__file__).resolve().parent / "results" / "trajopt.json"


def run(name: str, seq: list[str], repeats: int, cold_start: bool = True) -> dict:
    sc = load_scenario(name)
    prefix = Prefix.parse(";".join(seq), sc)
    t0 = time.perf_counter()
    configs = solve_prefix(sc, prefix).configurations
    kin_s = time.perf_counter() - t0
    q0 = load_robot().q_standing
    cold = [(q0.copy(), o) for _, o in configs]
    out = {"kinematic_s": kin_s}
    cases = (("warm", configs), ("cold", cold)) if cold_start else (("warm", configs),)
    for label, cfg in cases:
        times, iters, conv = [], [], []
        for _ in range(repeats):
            t = time.perf_counter()
            problem = build(sc, prefix, cfg)
            build_s = time.perf_counter() - t
            r = solve(problem)
            times.append(r.solve_time_s)
            iters.append(r.iterations)
            conv.append(r.converged)
        out[label] = {"median_solve_s": statistics.median(times), "solve_s": times,
                      "iterations": iters, "converged": conv, "status": r.status,
                      "j_res": r.j_res, "problem_build_s": build_s, "valid": r.valid,
                      "failures": r.failures, "durations": r.durations,
                      "timings": {k: v for k, v in r.timings.items() if k != "cache_hit"}}
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--only", choices=("lift", "throw"), default=None)
    ap.add_argument("--no-cold", action="store_true", help="skip the cold-start solves")
    args = ap.parse_args()
    res = {}
    if args.only in (None, "lift"):
        res["lift_and_place"] = run("scenario1", LIFT, args.repeats, not args.no_cold)
    if args.only in (None, "throw"):
        res["throw"] = run("scenario2", THROW, args.repeats, not args.no_cold)
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(res, indent=2))
    print(json.dumps(res, indent=2))


if __name__ == "__main__":
    main()
