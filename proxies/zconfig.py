"""The one builder of Zenoh configurations, for servers and clients alike.

Without a file: loopback-only defaults, multicast scouting off (no UDP on 224.0.0.224 and no
port on 0.0.0.0), gossip on for a router, the given mode and endpoints. With
``--zenoh-config FILE`` (a full Zenoh JSON5 configuration: routers, TLS, authentication, access
control) that file is the base; the mode and the endpoints given on the command line are
written over it.
"""

from __future__ import annotations

import json

import zenoh


class ConfigError(ValueError):
    """A configuration that cannot be built: one line naming the file or the endpoint."""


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
        try:
            cfg.insert_json5(f"{what}/endpoints", json.dumps(endpoints))
        except Exception:
            raise ConfigError(
                f"cannot {what} on {', '.join(endpoints)}: not a Zenoh endpoint "
                "(expected e.g. tcp/127.0.0.1:7447)"
            ) from None
    return cfg
