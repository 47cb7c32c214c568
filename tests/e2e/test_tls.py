"""A cluster over TLS with user/password and access control, configs from deploy/."""

from __future__ import annotations

import json
import shutil
import socket
import subprocess
from pathlib import Path

import pytest

from locoman.common.errors import TransportError
from locoman.common.transport import open_session
from tests.e2e.cluster import Proc, invariants, locoman
from tests.e2e.fuzzwire import forged_kin

DEPLOY = Path(__file__).resolve().parents[2] / "deploy"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def tls_setup(tmp_path):
    """Certificates from deploy/make-certs.sh, the deploy configs pointed at them."""
    if shutil.which("openssl") is None:
        pytest.skip("openssl is not installed")
    etc = tmp_path / "etc"
    subprocess.run(
        [str(DEPLOY / "make-certs.sh"), str(etc / "tls"), "localhost", "127.0.0.1"],
        check=True,
        capture_output=True,
    )
    (etc / "zenoh-users.txt").write_text("worker:s3cret-w\n")
    configs = {}
    for name, password in (("router", None), ("worker", "s3cret-w"), ("nopass", None)):
        source = "worker" if name == "nopass" else name
        text = (DEPLOY / "zenoh" / f"{source}.json5").read_text()
        text = text.replace("/etc/locoman/", f"{etc}/")
        if password:
            text = text.replace('"CHANGE-ME"', json.dumps(password))
        if name == "nopass":
            text = text.replace('user: "worker",', "").replace('password: "CHANGE-ME",', "")
        configs[name] = tmp_path / f"{name}.json5"
        configs[name].write_text(text)
    return configs


def test_tls_cluster_completes_and_needs_the_password(tls_setup, tmp_path):
    """Coordinator + two workers over tls/ with user/password finish a run; a client
    without the password cannot even open a session, so it cannot publish a result."""
    db, ep = str(tmp_path / "tls.db"), f"tls/127.0.0.1:{_free_port()}"
    coord = Proc(
        "coordinator",
        "--db",
        db,
        "--listen",
        ep,
        "--cluster",
        "sec",
        "--zenoh-config",
        str(tls_setup["router"]),
    )
    workers = Proc(
        "worker",
        "--count",
        "2",
        "--connect",
        ep,
        "--cluster",
        "sec",
        "--solver",
        "instant",
        "--zenoh-config",
        str(tls_setup["worker"]),
    )
    try:
        coord.wait_line(r"coordinator \w+: db ")
        out = locoman("submit", "scenario1", "--iterations", "20", "--db", db, "--wait", "--json")
        assert out.returncode == 0, out.stderr + coord.stderr + workers.stderr
        report = json.loads(out.stdout)
        assert report["status"] == "done" and report["iterations"] == 20
        for config in (tls_setup["nopass"], None):
            with pytest.raises(TransportError):
                s = open_session(
                    "client", connect=[ep], zenoh_config=str(config) if config else None
                )
                s.put(
                    "locoman/sec/results",
                    forged_kin(1, "x", "0" * 32).encode(),
                )
                s.close()
        plain = locoman(
            "worker",
            "--count",
            "1",
            "--connect",
            ep.replace("tls/", "tcp/"),
            "--connect-timeout",
            "0.5",
            "--cluster",
            "sec",
        )
        assert plain.returncode == 2 and "gave up connecting" in plain.stderr
    finally:
        assert workers.stop() == 0, workers.stderr
        assert coord.stop() == 0, coord.stderr
    rows = invariants(db, report["run_id"])
    assert all(r["kin_status"] != "forged" for r in rows)
    status = json.loads(locoman("status", "--db", db, "--json").stdout)
    assert status["coordinator"]["counters"].get("rejected_results", 0) == 0
