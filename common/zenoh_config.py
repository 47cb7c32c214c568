"""Zenoh session configs: our defaults, an optional ``--zenoh-config FILE`` underneath.

``FILE`` is Zenoh's own JSON5 configuration (TLS certificates, user/password
authentication, access control, ...). Whatever it says, four keys are ours: ``mode``
(router for the coordinator, client for a worker), ``listen/endpoints`` and
``connect/endpoints`` (from ``--listen``/``--connect``), and multicast scouting and gossip
(always off, so nothing leaves the configured endpoints).

A ``tls/`` or ``quic/`` endpoint is accepted only with a config that has the keys it
needs, and the files those keys name must be readable: listening needs
``transport.link.tls.listen_private_key`` and ``listen_certificate``, connecting needs
``transport.link.tls.root_ca_certificate`` (or their ``*_base64`` forms). Every problem
is one ``TransportError`` line naming the file and the key.
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path
from typing import Any

from locoman.common.errors import TransportError

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"

SECURE = ("tls/", "quic/")
TLS = "transport/link/tls/"
NEEDS = {
    "listen": ("listen_private_key", "listen_certificate"),
    "connect": ("root_ca_certificate",),
}


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    line = text[0] if text else type(exc).__name__
    return line.split(" at /", 1)[0]


def read_file(path: str):
    """``FILE`` -> a ``zenoh.Config``; a missing or malformed file is a one-line error."""
    import zenoh

    p = Path(path)
    if not p.is_file():
        raise TransportError(f"--zenoh-config {path}: no such file")
    if p.suffix not in (".json5", ".json", ".yaml", ".yml"):
        raise TransportError(f"--zenoh-config {path}: the file must end in .json5, .json or .yaml")
    try:
        return zenoh.Config.from_file(str(p))
    except Exception as exc:
        raise TransportError(f"--zenoh-config {path}: {_first_line(exc)}") from None


def _get(config: Any, key: str) -> Any:
    try:
        return json.loads(config.get_json(key))
    except Exception:
        return None


def check_secure(endpoints: list[str], role: str, config: Any, path: str | None) -> None:
    """``tls/``/``quic/`` endpoints need their keys in the config (see the module doc)."""
    secure = [e for e in endpoints if e.startswith(SECURE)]
    if not secure:
        return
    if config is None:
        raise TransportError(
            f"{secure[0]} needs --zenoh-config FILE with transport.link.tls."
            + " and ".join(NEEDS[role])
            + " (see deploy/README.md)"
        )
    for key in NEEDS[role]:
        value = _get(config, TLS + key)
        if value is None and _get(config, TLS + key + "_base64") is None:
            raise TransportError(
                f"--zenoh-config {path}: {secure[0]} needs transport.link.tls.{key} "
                f"(a PEM file) or {key}_base64"
            )
        if value is not None and not (isinstance(value, str) and os.access(value, os.R_OK)):
            raise TransportError(
                f"--zenoh-config {path}: transport.link.tls.{key} = {value!r}: "
                "no such readable file"
            )


def check_endpoint(endpoint: str) -> str:
    """Accept ``tcp/HOST:PORT`` (or udp/tls/quic/unixsock-stream); raise a clear error otherwise."""
    if not isinstance(endpoint, str) or not re.match(
        r"^(tcp|udp|tls|quic|ws)/[^:]+:\d+$|"
        r"^unixsock-stream/.+$",
        endpoint,
    ):
        raise TransportError(
            f"invalid Zenoh endpoint {endpoint!r}; expected e.g. {DEFAULT_ENDPOINT}"
        )
    return endpoint


def config_json(
    mode: str, listen: list[str] | None = None, connect: list[str] | None = None
) -> str:
    """The JSON5 config of a session: scouting and gossip off, explicit endpoints only."""
    if mode not in ("router", "client", "peer"):
        raise TransportError(f"unknown Zenoh mode {mode!r}")
    config = {
        "mode": mode,
        "listen": {"endpoints": [check_endpoint(e) for e in listen or []]},
        "connect": {"endpoints": [check_endpoint(e) for e in connect or []]},
        "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
    }
    return json.dumps(config)


def load_config(mode: str, listen: list[str], connect: list[str], path: str | None = None):
    """The ``zenoh.Config`` of a session: ``path`` (if any) under our four keys."""
    import zenoh

    if mode not in ("router", "client", "peer"):
        raise TransportError(f"unknown Zenoh mode {mode!r}; valid: router, client, peer")
    listen = [check_endpoint(e) for e in listen]
    connect = [check_endpoint(e) for e in connect]
    config = read_file(path) if path else None
    check_secure(listen, "listen", config, path)
    check_secure(connect, "connect", config, path)
    ours = {
        "mode": mode,
        "listen/endpoints": listen,
        "connect/endpoints": connect,
        "scouting/multicast/enabled": False,
        "scouting/gossip/enabled": False,
    }
    if config is None:
        return zenoh.Config.from_json5(config_json(mode, listen, connect))
    for key, value in ours.items():
        try:
            config.insert_json5(key, json.dumps(value))
        except Exception as exc:
            raise TransportError(
                f"--zenoh-config {path}: cannot set {key}: {_first_line(exc)}"
            ) from None
    return config


def check_endpoint_config(endpoint: str, role: str, path: str | None) -> str:
    """What the CLI checks before it starts anything: the endpoint's syntax and, for
    ``tls/``/``quic/``, the config keys it needs. Returns the endpoint."""
    check_endpoint(endpoint)
    config = read_file(path) if path else None
    check_secure([endpoint], role, config, path)
    return endpoint
