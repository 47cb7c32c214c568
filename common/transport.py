"""Zenoh session configuration and the key expressions of the job queue.

Everything lives under ``locoman/<cluster>/``:

=======================================  ================================================
``locoman/<c>/workers/<kind>/<id>``      liveliness token of a worker (kind kin|to|any)
``locoman/<c>/ready``                    ``Ready`` pull credits, worker -> coordinator
``locoman/<c>/jobs/<id>``                ``Job`` for that one worker, coordinator -> worker
``locoman/<c>/results``                  ``KinResult``/``ToResult``/``JobFailed`` -> coordinator
=======================================  ================================================

The coordinator opens a *router* session listening on one endpoint (default
``tcp/127.0.0.1:7447``); workers open *client* sessions connecting to it. Multicast
scouting and gossip are off in both, so nothing leaves the configured endpoints.
``--zenoh-config FILE`` (Zenoh's own JSON5 format: TLS, user/password, access control)
supplies everything else; see ``common.zenoh_config``.
"""

from __future__ import annotations

import re
import socket

from locoman.common.errors import TransportError
from locoman.common.wire import NAME
from locoman.common.zenoh_config import (  # noqa: F401 - check_endpoint, config_json re-exported
    DEFAULT_ENDPOINT,
    check_endpoint,
    config_json,
    load_config,
)

DEFAULT_CLUSTER = "default"
WORKER_KINDS = ("kin", "to", "any")


def _check_name(what: str, name: str) -> str:
    if not isinstance(name, str) or not NAME.match(name):
        raise TransportError(f"invalid {what} {name!r}: use letters, digits, '_', '-', '.'")
    return name


class Keys:
    """The key expressions of one cluster."""

    def __init__(self, cluster: str = DEFAULT_CLUSTER) -> None:
        self.cluster = _check_name("cluster name", cluster)
        self.base = f"locoman/{cluster}"

    @property
    def ready(self) -> str:
        return f"{self.base}/ready"

    @property
    def results(self) -> str:
        return f"{self.base}/results"

    @property
    def workers(self) -> str:
        """Liveliness selector matching every worker token."""
        return f"{self.base}/workers/**"

    def worker_token(self, kind: str, worker_id: str) -> str:
        if kind not in WORKER_KINDS:
            raise TransportError(f"unknown worker kind {kind!r}; valid: {', '.join(WORKER_KINDS)}")
        return f"{self.base}/workers/{kind}/{_check_name('worker id', worker_id)}"

    def jobs_for(self, worker_id: str) -> str:
        return f"{self.base}/jobs/{_check_name('worker id', worker_id)}"

    def parse_worker_token(self, key: str) -> tuple[str, str] | None:
        """``locoman/<c>/workers/<kind>/<id>`` -> (kind, id); None for any other key."""
        prefix = f"{self.base}/workers/"
        if not key.startswith(prefix):
            return None
        parts = key[len(prefix) :].split("/")
        if len(parts) != 2 or parts[0] not in WORKER_KINDS or not NAME.match(parts[1]):
            return None
        return parts[0], parts[1]


def open_session(
    mode: str,
    listen: list[str] | None = None,
    connect: list[str] | None = None,
    zenoh_config: str | None = None,
):
    """Open a Zenoh session; any failure becomes a one-line ``TransportError``."""
    import zenoh

    config = load_config(mode, listen or [], connect or [], zenoh_config)
    try:
        return zenoh.open(config)
    except Exception as exc:  # zenoh raises ZError with a multi-line message
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        first = re.sub(r"\s+at /\S+\.rs:\d+\.?$", "", first)
        where = ", ".join((listen or []) + (connect or []))
        raise TransportError(f"cannot open Zenoh {mode} session on {where}: {first}") from None


def open_router(listen: str = DEFAULT_ENDPOINT, zenoh_config: str | None = None):
    """The coordinator's router session, listening on ``listen`` only."""
    return open_session("router", listen=[listen], zenoh_config=zenoh_config)


def open_client(connect: str = DEFAULT_ENDPOINT, zenoh_config: str | None = None):
    """A worker's client session, connected to the coordinator's router."""
    return open_session("client", connect=[connect], zenoh_config=zenoh_config)


def free_local_endpoint() -> str:
    """A ``tcp/127.0.0.1:PORT`` endpoint on a port that was free a moment ago (tests, run)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    return f"tcp/127.0.0.1:{port}"
