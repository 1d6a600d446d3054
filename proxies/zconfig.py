"""The one builder of Zenoh configurations, for servers and clients alike.

Without a file: loopback-only defaults, multicast scouting off (no UDP on 224.0.0.224 and no
port on 0.0.0.0), gossip on for a router, the given mode and endpoints. With
``--zenoh-config FILE`` (a full Zenoh JSON5 configuration: routers, TLS, authentication, access
control) that file is the base; the mode and the endpoints given on the command line are
written over it.
"""

from __future__ import annotations

import json
import re

import zenoh


class ConfigError(ValueError):
    """A configuration that cannot be built: one line naming the file or the endpoint."""


#: Zenoh's locators with a port: ``proto/host:port`` (an IPv6 host in brackets).
_LOCATOR = re.compile(r"(tcp|udp|tls|quic|ws)/(\[[^\]]+\]|[^/:\[\]]+):([0-9]+)(#.*)?")


def check_endpoint(endpoint: str, what: str = "connect") -> None:
    """A one-line error for an endpoint Zenoh would refuse with a page of Rust (or accept)."""
    if endpoint.startswith("unixsock-stream/"):
        return
    m = _LOCATOR.fullmatch(endpoint)
    if m is None:
        raise ConfigError(
            f"cannot {what} on {endpoint}: not a Zenoh endpoint "
            "(expected PROTOCOL/HOST:PORT, e.g. tcp/127.0.0.1:7447)"
        )
    port = int(m.group(3))
    lowest = 0 if what == "listen" else 1  # listening on port 0 takes any free port
    if not lowest <= port <= 65535:
        raise ConfigError(
            f"cannot {what} on {endpoint}: port {port} is not a port ({lowest}-65535)"
        )


def config(
    mode: str,
    listen: list[str] | None = None,
    connect: list[str] | None = None,
    file: str | None = None,
) -> zenoh.Config:
    """A Zenoh config for a ``mode`` ("router" or "client") session."""
    if file:
        try:
            cfg = zenoh.Config.from_file(file)
        except Exception as e:
            raise ConfigError(f"{file}: not a usable Zenoh config ({e})") from None
    else:
        cfg = zenoh.Config()
        cfg.insert_json5("scouting/multicast/enabled", "false")
        if mode == "router":  # routers tell each other about peers; a client needs none
            cfg.insert_json5("scouting/gossip/enabled", "true")
    cfg.insert_json5("mode", json.dumps(mode))
    for what, endpoints in (("listen", listen), ("connect", connect)):
        if not endpoints:
            continue
        for ep in endpoints:
            check_endpoint(ep, what)
        try:
            cfg.insert_json5(f"{what}/endpoints", json.dumps(endpoints))
        except Exception:
            raise ConfigError(
                f"cannot {what} on {', '.join(endpoints)}: not a Zenoh endpoint "
                "(expected e.g. tcp/127.0.0.1:7447)"
            ) from None
    return cfg
