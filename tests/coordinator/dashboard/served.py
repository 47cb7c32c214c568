"""A ``locoman dashboard`` process on a free loopback port, and plain GETs to it."""

from __future__ import annotations

import json
import urllib.error
import urllib.request
from contextlib import contextmanager

from tests.e2e.cluster import Proc


@contextmanager
def dashboard(db, *args: str):
    """``locoman dashboard --db DB --port 0 ARGS``; yields (process, base URL); stopped
    with Ctrl-C after, which must end it cleanly."""
    proc = Proc("dashboard", "--db", str(db), "--port", "0", *args)
    try:
        line = proc.wait_line(r"^dashboard: http://", timeout=60)
        url = line.split()[1].split("#")[0]
        assert url.startswith("http://127.0.0.1:"), line
        yield proc, url
    finally:
        code = proc.stop()
    assert code == 0, proc.stderr


def get(url: str, method: str = "GET") -> tuple[int, bytes]:
    """(status, body) of one request to the dashboard (loopback only)."""
    assert url.startswith("http://127.0.0.1:")
    request = urllib.request.Request(url, method=method)
    try:
        with urllib.request.urlopen(request, timeout=60) as response:
            return response.status, response.read()
    except urllib.error.HTTPError as exc:
        return exc.code, exc.read()


def get_json(url: str) -> tuple[int, dict]:
    status, body = get(url)
    return status, json.loads(body)
