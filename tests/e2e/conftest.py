"""Fixtures of the cluster tests that need more than one network namespace."""

from __future__ import annotations

import itertools
import os
import shutil

import pytest

from tests.e2e.cluster import kill_netns, need, sh

_NEXT = itertools.count()


@pytest.fixture
def namespaces():
    """(coordinator namespace, worker namespace, coordinator address): two network
    namespaces joined by a veth pair, 10.200.N.1 and 10.200.N.2, no route out. Every
    process left in them is SIGKILLed and both are deleted afterwards, even on failure."""
    need(os.geteuid() == 0, "network namespaces need root (CI runs as root)")
    need(shutil.which("ip") is not None, "the `ip` tool (iproute2) is not installed")
    tag = f"{os.getpid()}{next(_NEXT)}"
    net = 1 + os.getpid() % 250
    a, b = f"lm{tag}c", f"lm{tag}w"
    va, vb = f"lmv{tag}c", f"lmv{tag}w"
    steps = [
        ("netns", "add", a),
        ("netns", "add", b),
        ("link", "add", va, "type", "veth", "peer", "name", vb),
        ("link", "set", va, "netns", a),
        ("link", "set", vb, "netns", b),
        ("-n", a, "addr", "add", f"10.200.{net}.1/24", "dev", va),
        ("-n", b, "addr", "add", f"10.200.{net}.2/24", "dev", vb),
        ("-n", a, "link", "set", va, "up"),
        ("-n", b, "link", "set", vb, "up"),
        ("-n", a, "link", "set", "lo", "up"),
        ("-n", b, "link", "set", "lo", "up"),
    ]
    try:
        for step in steps:
            out = sh("ip", *step)
            need(
                out.returncode == 0,
                f"cannot set up network namespaces (ip {' '.join(step)}: {out.stderr.strip()})",
            )
        yield a, b, f"10.200.{net}.1"
    finally:
        for ns in (a, b):
            try:
                kill_netns(ns)
            finally:
                sh("ip", "netns", "del", ns)
        sh("ip", "link", "del", va)  # only if it never moved into its namespace
