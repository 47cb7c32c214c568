"""≥ 10 000 bad messages on every key of a live cluster during a run: nothing dies."""

from __future__ import annotations

import json
import random

import zenoh

from locoman.common.messages import Ready
from locoman.common.transport import free_local_endpoint, open_client
from tests.e2e.cluster import Proc, invariants, locoman, progress, wait_until
from tests.e2e.fuzzwire import bad, forged_kin

PER_KEY = 10_000
BATCH = 500
FORGED = 500
GHOST_READIES = 200
BAD_TOKENS = ("locoman/fz/workers/gpu/x", "locoman/fz/workers/kin/a/b", "locoman/fz/workers/any")


def _status(db):
    out = locoman("status", "--db", db, "--json")
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def _workers(db):
    return json.loads(locoman("workers", "--db", db, "--json").stdout)


def test_live_fuzz_kills_nothing_and_every_message_is_counted(tmp_path):
    """40 000 generated bad messages (10 000 on ready, results and each worker's job key),
    500 forged results, 200 credits from ghosts and 3 bad liveliness tokens during a run:
    coordinator and both workers stay up, the run completes with the tree invariants, and
    the coordinator's and workers' counters equal what was sent."""
    db, ep = str(tmp_path / "fz.db"), free_local_endpoint()
    coord = Proc("coordinator", "--db", db, "--listen", ep, "--cluster", "fz")
    coord.wait_line(r"coordinator \w+: db ")
    workers = [
        Proc("worker", "--count", "1", "--connect", ep, "--cluster", "fz", "--solver", "sleep:0.2")
        for _ in range(2)
    ]
    client = open_client(ep)
    tokens = []
    try:
        wait_until(lambda: len(_workers(db)) == 2, 30, "two live workers")
        ids = sorted(w["id"] for w in _workers(db))
        run_id = int(locoman("submit", "scenario1", "--iterations", "40", "--db", db).stdout)
        wait_until(lambda: progress(db, run_id)["status"] == "running", 10, "run started")
        keys = {"ready": "locoman/fz/ready", "results": "locoman/fz/results"}
        keys.update({f"jobs {w}": f"locoman/fz/jobs/{w}" for w in ids})
        tokens = [client.liveliness().declare_token(k) for k in BAD_TOKENS]
        rng = random.Random(14)
        block = zenoh.CongestionControl.BLOCK
        sent = dict.fromkeys(keys, 0)
        while min(sent.values()) < PER_KEY:
            for name, key in keys.items():
                kind = name.split()[0]
                for _ in range(BATCH):
                    client.put(key, bad(rng, kind), congestion_control=block)
                sent[name] += BATCH
        running = progress(db, run_id)["iterations"] < 40
        for i in range(FORGED):
            forged = forged_kin(1 + i % 60, rng.choice(ids), f"{rng.getrandbits(128):032x}")
            client.put(keys["results"], forged.encode(), congestion_control=block)
        for i in range(GHOST_READIES):
            ghost = Ready(worker=f"ghost-{i}", kind="any", host="h", pid=1, bad_messages=0)
            client.put(keys["ready"], ghost.encode(), congestion_control=block)
        wait_until(lambda: progress(db, run_id)["status"] == "done", 120, "run done")

        def counted():
            c = _status(db)["coordinator"]["counters"]
            w = {x["id"]: x["bad_messages"] for x in _workers(db)}
            return c, w

        expect_coord = sent["ready"] + sent["results"]

        def settled():
            c, w = counted()
            return (
                c.get("bad_messages", 0) >= expect_coord
                and all(w.get(i, 0) >= sent[f"jobs {i}"] for i in ids)
                and c.get("rejected_results", 0) >= FORGED
            )

        wait_until(settled, 60, "every message counted")
        counters, worker_bad = counted()
    finally:
        for t in tokens:
            t.undeclare()
        client.close()
        alive = [coord.alive()] + [w.alive() for w in workers]
        for w in workers:
            w.stop()
        coord.stop()
    assert alive == [True, True, True], coord.stderr
    assert counters["bad_messages"] == expect_coord
    assert counters["bad_messages_ready"] == sent["ready"]
    assert counters["bad_messages_results"] == sent["results"]
    assert worker_bad == {i: sent[f"jobs {i}"] for i in ids}
    assert counters["rejected_results"] == FORGED
    assert counters["ready_not_live"] >= GHOST_READIES
    assert counters["bad_liveliness"] == len(BAD_TOKENS)
    assert counters.get("internal_errors", 0) == 0
    rows = invariants(db, run_id)
    assert len(rows) == 41 and all(r["kin_status"] != "forged" for r in rows)
    print(f"fuzz: {sum(sent.values())} bad messages sent; run still going after: {running}")
    # the log is rate-limited: far fewer warning lines than bad messages
    assert coord.stderr.count("dropped a bad message") < 100
