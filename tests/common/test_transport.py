"""Key expressions and Zenoh session configs (scouting off, loopback only)."""

from __future__ import annotations

import json
import queue
import time

import pytest

from locoman.common.errors import TransportError
from locoman.common.transport import (
    Keys,
    check_endpoint,
    config_json,
    free_local_endpoint,
    open_client,
    open_router,
)


def test_keys_live_under_the_cluster():
    """Every key is under locoman/<cluster>/ and worker tokens parse back."""
    k = Keys("c1")
    assert k.ready == "locoman/c1/ready" and k.results == "locoman/c1/results"
    assert k.jobs_for("w-1") == "locoman/c1/jobs/w-1"
    token = k.worker_token("kin", "w-1")
    assert token == "locoman/c1/workers/kin/w-1"
    assert k.parse_worker_token(token) == ("kin", "w-1")
    assert k.parse_worker_token("locoman/c2/workers/kin/w") is None
    with pytest.raises(TransportError):
        Keys("a/b")
    with pytest.raises(TransportError):
        k.worker_token("gpu", "w")


def test_configs_turn_scouting_off():
    """Multicast scouting and gossip are off; only the given endpoints are used."""
    cfg = json.loads(config_json("router", listen=["tcp/127.0.0.1:7447"]))
    assert cfg["scouting"] == {"multicast": {"enabled": False}, "gossip": {"enabled": False}}
    assert cfg["listen"]["endpoints"] == ["tcp/127.0.0.1:7447"]
    with pytest.raises(TransportError, match="invalid Zenoh endpoint"):
        check_endpoint("localhost:7447")


def test_router_and_client_talk_on_loopback():
    """A client connected to the router's loopback endpoint reaches its subscriber."""
    ep = free_local_endpoint()
    router = open_router(ep)
    client = open_client(ep)
    try:
        got: queue.SimpleQueue = queue.SimpleQueue()
        sub = router.declare_subscriber("locoman/t/x", lambda s: got.put(s.payload.to_bytes()))
        time.sleep(0.2)
        client.put("locoman/t/x", b"hi")
        assert got.get(timeout=5) == b"hi"
        sub.undeclare()
    finally:
        client.close()
        router.close()


def test_busy_port_is_a_clear_error():
    """Listening on a taken endpoint raises a one-line TransportError."""
    ep = free_local_endpoint()
    router = open_router(ep)
    try:
        with pytest.raises(TransportError, match="cannot open Zenoh router"):
            open_router(ep)
    finally:
        router.close()
