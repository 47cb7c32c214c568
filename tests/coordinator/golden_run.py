"""The golden search: scenario 1 with the paper's rules, seed 5, one instant worker; its
tree node by node.

``python -m tests.coordinator.golden_run`` (re)writes ``golden/instant-seed5.json``;
``test_golden.py`` runs the same search and compares node by node. The file was
recorded before the coordinator was split into tree logic and recorder, so a
match says the refactor kept the search's behaviour.
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

from locoman.common.transport import free_local_endpoint
from locoman.coordinator import store
from locoman.coordinator.params import run_params
from locoman.coordinator.queue.service import Coordinator, submit_run
from locoman.workers.pool import Pool
from locoman.workers.service import WorkerConfig

GOLDEN = Path(__file__).parent / "golden" / "instant-seed5.json"
SEED, ITERATIONS, DEPTH = 5, 60, 3
NODE_FIELDS = (
    "depth",
    "status",
    "terminal",
    "goal",
    "exhausted",
    "visits",
    "cost_sum",
    "j_kin",
    "j_to",
    "successor_order",
    "next_successor",
)


def _number(v):
    return round(v, 9) if isinstance(v, float) else v


def dump(conn, run_id: int) -> dict:
    """The run's tree (by prefix, creation order) and its solutions, JSON-ready."""
    nodes = store.run_nodes(conn, run_id)
    by_id = {n["id"]: n["prefix"] for n in nodes}
    tree = [{"prefix": n["prefix"], **{k: _number(n[k]) for k in NODE_FIELDS}} for n in nodes]
    for entry, row in zip(tree, nodes, strict=True):
        entry["terminal"], entry["goal"], entry["exhausted"] = (
            bool(row["terminal"]),
            bool(row["goal"]),
            bool(row["exhausted"]),
        )
    sols = conn.execute(
        store.solutions.select()
        .add_columns(store.jobs.c.guess_id)
        .join(store.jobs, store.jobs.c.id == store.solutions.c.job_id)
        .where(store.solutions.c.run_id == run_id)
        .order_by(store.solutions.c.id)
    ).mappings()
    solutions, retries = [], []
    for s in sols:
        validated = s["validated"]
        if s["guess_id"] is not None:  # a retry (coordinator.search.retry): recorded after the file
            retries.append({"prefix": by_id[s["node_id"]], "validated": bool(validated)})
            continue
        solutions.append(
            {
                "prefix": by_id[s["node_id"]],
                "validated": bool(validated),
                "j_to": _number(s["j_to"]),
                "j_res": _number(s["j_res"]),
                "j_jerk": _number(s["j_jerk"]),
            }
        )
    run = store.get_run(conn, run_id)
    return {
        "seed": SEED,
        "iterations": ITERATIONS,
        "depth": DEPTH,
        "status": str(run["status"]),
        "iterations_done": run["iterations_done"],
        "nodes": tree,
        "solutions": solutions,
        "retries": retries,
    }


def record(db: Path, timeout_s: float = 120.0) -> dict:
    """Run the golden search on a fresh database with one instant worker process."""
    import time

    c = Coordinator(db, free_local_endpoint(), cluster="golden", pickup_s=0.1).open()
    try:
        run = run_params("scenario1", ITERATIONS, DEPTH, SEED, rules="paper")
        run_id = submit_run(c.engine, run)
        config = WorkerConfig(connect=c.listen, cluster="golden", solver="instant")
        with Pool(config, 1):
            deadline = time.monotonic() + timeout_s
            while run_id not in c.scheduler.finished:
                if time.monotonic() > deadline:
                    raise AssertionError("the golden search did not finish in time")
                c.step(0.05)
        with c.engine.begin() as conn:
            return dump(conn, run_id)
    finally:
        c.close()


if __name__ == "__main__":
    with tempfile.TemporaryDirectory() as tmp:
        out = record(Path(tmp) / "golden.db")
    GOLDEN.parent.mkdir(exist_ok=True)
    GOLDEN.write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {GOLDEN}: {len(out['nodes'])} nodes", file=sys.stderr)
