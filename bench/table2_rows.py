"""Table II's rows, the paper's values, and the table ``bench_table2.py`` prints.

``ROWS`` are the nine rows of the paper's Table II (key in a run's figures, label);
``PAPER`` its values (mean ± std over 5 runs); ``aggregate`` gives mean ± std (n) over
the seeds of one scenario; ``table`` renders ours next to the paper's with footnotes
(expansions vs paper iterations, wall time and workers, TO solves, families, audits).
Runs with ``--simulate`` add ``SIM_ROW`` (validated solutions that executed in MuJoCo;
the paper has none) and a footnote with the executed share.
"""

from __future__ import annotations

import statistics

from locoman.coordinator.owners.audit import describe, wilson

ROWS = (
    ("validated", "Converged TO solutions"),
    ("first_solution_s", "Time to first solution [s]"),
    ("time_per_solution_s", "Time per solution [s]"),
    ("false_negative_rate", "Pruning False Negative Rate"),
    ("total_s", "Total time [s]"),
    ("kin_total_s", "Total Kinematic solve time [s]"),
    ("kin_avg_s", "Avg. Kinematic solve time [s]"),
    ("to_total_s", "Total TO solve time [s]"),
    ("to_avg_s", "Avg. TO solve time [s]"),
)
EXTRA = (
    "expansions",
    "iterations_paper",
    "wall_s",
    "workers",
    "to_solves",
    "solver_converged",
    "retries",
    "retries_validated",
    "feasible_nodes",
    "pruned_nodes",
    "simulated",
    "executed",
)
SIM_ROW = ("executed", "Executed in MuJoCo (of the validated)")

# Table II of the paper: mean and std over 5 runs (Time per solution has no std there);
# scenario 1: 250 MCTS iterations, scenario 2: 2000.
PAPER = {
    "scenario1": {
        "validated": {"mean": 26.8, "std": 7.3},
        "first_solution_s": {"mean": 103.2, "std": 116.0},
        "time_per_solution_s": {"mean": 77.7, "std": None},
        "false_negative_rate": {"mean": 0.0, "std": 0.0},
        "total_s": {"mean": 2082.3, "std": 146.8},
        "kin_total_s": {"mean": 105.5, "std": 1.5},
        "kin_avg_s": {"mean": 0.74, "std": 0.28},
        "to_total_s": {"mean": 1976.8, "std": 146.6},
        "to_avg_s": {"mean": 28.2, "std": 1.3},
        "iterations": 250,
        "runs": 5,
    },
    "scenario2": {
        "validated": {"mean": 6.0, "std": 4.1},
        "first_solution_s": {"mean": 566.5, "std": 198.5},
        "time_per_solution_s": {"mean": 209.4, "std": None},
        "false_negative_rate": {"mean": 0.0059, "std": 0.0053},
        "total_s": {"mean": 1256.7, "std": 137.8},
        "kin_total_s": {"mean": 1017.5, "std": 45.5},
        "kin_avg_s": {"mean": 1.2, "std": 0.03},
        "to_total_s": {"mean": 369.2, "std": 178.6},
        "to_avg_s": {"mean": 34.5, "std": 3.2},
        "iterations": 2000,
        "runs": 5,
    },
}


def aggregate(runs: list[dict]) -> dict:
    """mean, std (None below two values) and n of every numeric row over the runs."""
    mean, std, n = {}, {}, {}
    for key in [k for k, _ in ROWS] + list(EXTRA):
        values = [r[key] for r in runs if r.get(key) is not None]
        n[key] = len(values)
        mean[key] = statistics.fmean(values) if values else None
        std[key] = statistics.stdev(values) if len(values) >= 2 else None
    families: dict[str, int] = {}
    for r in runs:
        for family, count in r["families"].items():
            families[family] = families.get(family, 0) + count
    out = {"runs": runs, "mean": mean, "std": std, "n": n, "families": families}
    return out | {"fn_pooled": pooled([r["audit"] for r in runs if r.get("audit")])}


def pooled(audits: list[dict]) -> dict:
    """Every seed's audit together: false negatives, audited, rate, Wilson 95 % interval."""
    fn = sum(a["false_negatives"] for a in audits)
    n = sum(a["audited"] for a in audits)
    interval = wilson(fn, n)
    return {
        "false_negatives": fn,
        "audited": n,
        "rate": fn / n if n else None,
        "interval_95": list(interval) if interval else None,
    }


def num(x: float | None, fmt: str = ".4g") -> str:
    return "—" if x is None else format(x, fmt)


def cell(mean: float | None, std: float | None, n: int | None = None, fmt: str = ".4g") -> str:
    """``mean ± std (n)``; without std ``mean (n)``; "—" without a mean."""
    if mean is None:
        return "—"
    out = num(mean, fmt) if std is None else f"{num(mean, fmt)} ± {num(std, fmt)}"
    return out if n is None else f"{out} ({n})"


def table(result: dict) -> str:
    names = list(result["scenarios"])
    header = ["Metric"]
    for name in names:
        header += [f"{name} ours", f"{name} paper"]
    lines = [header]
    simulated = any(agg["n"]["executed"] for agg in result["scenarios"].values())
    for key, label in ROWS + ((SIM_ROW,) if simulated else ()):
        line = [label]
        for name in names:
            agg = result["scenarios"][name]
            paper = PAPER.get(name, {}).get(key, {})
            line.append(cell(agg["mean"][key], agg["std"][key], agg["n"][key]))
            line.append(cell(paper.get("mean"), paper.get("std"), fmt="g"))  # as printed
        lines.append(line)
    widths = [max(len(row[k]) for row in lines) for k in range(len(header))]
    text_lines = [
        "  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)).rstrip() for row in lines
    ]
    text_lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(text_lines) + "\n\n" + "\n".join(footnotes(result))


def footnotes(result: dict) -> list[str]:
    out = ["ours: mean ± std (n runs) over seeds; paper: Table II, mean ± std over 5 runs."]
    for name, agg in result["scenarios"].items():
        m, s, n = agg["mean"], agg["std"], agg["n"]
        paper_it = PAPER.get(name, {}).get("iterations")
        out.append(f"{name}:")
        out.append(
            f"  expansions {cell(m['expansions'], s['expansions'], n['expansions'])}"
            f" / paper iterations {cell(m['iterations_paper'], s['iterations_paper'])}"
            f" (paper: {num(paper_it)}; a terminal node is exhausted, never selected"
            " again, so each iteration is one expansion)"
        )
        workers = sorted({r["workers"] for r in agg["runs"] if r["workers"] is not None})
        out.append(
            f"  wall time {cell(m['wall_s'], s['wall_s'], n['wall_s'])} s"
            f" with {'/'.join(map(str, workers)) or '—'} workers"
        )
        out.append(
            f"  TO solves {cell(m['to_solves'], s['to_solves'])}, solver-converged "
            f"{cell(m['solver_converged'], s['solver_converged'])}, validated "
            f"{cell(m['validated'], s['validated'])}; of them retries from a sibling "
            f"{cell(m['retries'], s['retries'])}, validated "
            f"{cell(m['retries_validated'], s['retries_validated'])}"
        )
        if n["executed"]:
            executed = sum(r["executed"] for r in agg["runs"] if r.get("executed") is not None)
            total = sum(r["simulated"] for r in agg["runs"] if r.get("simulated") is not None)
            share = f" ({executed / total:.0%})" if total else ""
            out.append(
                f"  executed in MuJoCo {cell(m['executed'], s['executed'], n['executed'])} of "
                f"{cell(m['simulated'], s['simulated'])} simulated; all seeds {executed} of "
                f"{total}{share}"
            )
        fams = ", ".join(f"{f} ×{c}" for f, c in sorted(agg["families"].items(), key=_most))
        out.append(f"  families found (validated, all seeds): {fams or '—'}")
        for r in agg["runs"]:
            out.append(f"  seed {r['seed']}: {audit_line(r['audit'])}")
        out.append(f"  {pooled_line(agg['fn_pooled'])}")
    return out


def pooled_line(p: dict) -> str:
    """The pooled audit (``pooled``) in one line."""
    if not p["audited"]:
        return "FN pooled over seeds: —"
    low, high = p["interval_95"]
    return (
        f"FN pooled over seeds: {p['false_negatives']} of {p['audited']}, rate "
        f"{p['rate']:.4f} (95 % {low:.4f}..{high:.4f})"
    )


def _most(item: tuple[str, int]) -> tuple[int, str]:
    return -item[1], item[0]


def audit_line(summary: dict | None) -> str:
    return "FN audit —" if summary is None else describe(summary)
