"""The one builder of Zenoh configurations, for servers and clients alike.

zenstage's defaults are safe: loopback-only endpoints, multicast scouting off (no UDP on
224.0.0.224 and no port on 0.0.0.0), gossip on for a router, and Zenoh's low-latency unicast
transport (``LOWLATENCY``: a lockstep step is one small message each way). A
``--zenoh-config FILE`` (Zenoh's JSON5: routers, TLS, authentication, access control) is
merged *over* those defaults, key by key: what the file says wins, what it does not say keeps
zenstage's value (so ``{}`` changes nothing, and a TLS file need not repeat the scouting
settings). Endpoints given on the command line win over the file's; without them the file's,
and without those the loopback default.

Zenoh's own errors quote Rust source paths; every error here is one line naming the file or
the endpoint (:class:`ConfigError`).
"""

from __future__ import annotations

import copy
import json
import re
from typing import Any

import zenoh

#: Zenoh's locators with a port: ``proto/host:port`` (an IPv6 host in brackets).
_LOCATOR = re.compile(r"(tcp|udp|tls|quic|ws)/(\[[^\]]+\]|[^/:\[\]]+):([0-9]+)(#.*)?")
#: Addresses that only this machine can reach.
LOOPBACK = ("127.0.0.1", "localhost", "[::1]")


#: Chosen: Zenoh's low-latency unicast transport (no batching, QoS off, which it requires).
#: Measured 2026-12-18, 3 alternating pairs of 900 s S1 lockstep episodes: 8.3-9.3 s wall
#: against 9.7-10.1 s with Zenoh's default transport, and about a fifth less CPU for a raw
#: round trip (112-140 us against 144-183 us a side). Zenoh negotiates it per link: a peer
#: without it still connects. A config file that turns QoS on gets the default transport.
LOWLATENCY = {"unicast": {"lowlatency": True, "qos": {"enabled": False}}}


class ConfigError(ValueError):
    """A configuration that cannot be built: one line naming the file or the endpoint."""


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


def is_loopback(endpoint: str) -> bool:
    m = _LOCATOR.fullmatch(endpoint)
    return endpoint.startswith("unixsock-stream/") or (m is not None and m.group(2) in LOOPBACK)


def defaults(mode: str) -> dict[str, Any]:
    """zenstage's safe defaults for a ``mode`` session (before any file)."""
    d: dict[str, Any] = {"mode": mode, "scouting": {"multicast": {"enabled": False}}}
    if mode == "router":  # routers tell each other about peers; a client needs none
        d["scouting"]["gossip"] = {"enabled": True}
    d["transport"] = copy.deepcopy(LOWLATENCY)
    return d


def merge(base: dict, over: dict) -> dict:
    """``over`` written into ``base`` key by key (maps merged, anything else replaced)."""
    out = dict(base)
    for k, v in over.items():
        out[k] = merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def read_file(file: str) -> dict[str, Any]:
    """A Zenoh JSON5 configuration file as a dict (one line naming the file if it is not)."""
    import json5

    try:
        with open(file, encoding="utf-8") as f:
            data = json5.load(f)
    except FileNotFoundError:
        raise ConfigError(f"{file}: no such Zenoh config file") from None
    except (OSError, UnicodeDecodeError) as e:
        raise ConfigError(f"{file}: cannot read ({getattr(e, 'strerror', None) or e})") from None
    except ValueError as e:
        raise ConfigError(f"{file}: not JSON5 ({str(e).splitlines()[0]})") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{file}: a Zenoh config is a JSON5 object, got {type(data).__name__}")
    return data


def settings(
    mode: str,
    listen: list[str] | None = None,
    connect: list[str] | None = None,
    file: str | None = None,
    default_listen: list[str] | None = None,
) -> dict[str, Any]:
    """The merged settings (a dict) a session gets; :func:`config` builds them."""
    d = defaults(mode)
    if file:
        own = read_file(file)
        d = merge(d, own)
        mine = own.get("transport")
        unicast = mine.get("unicast") if isinstance(mine, dict) else None
        qos = unicast.get("qos") if isinstance(unicast, dict) else None
        if isinstance(qos, dict) and qos.get("enabled") is True and "lowlatency" not in unicast:
            d["transport"]["unicast"]["lowlatency"] = False  # QoS wanted: Zenoh's default
    d["mode"] = mode
    for what, endpoints in (("listen", listen), ("connect", connect)):
        if endpoints:
            d = merge(d, {what: {"endpoints": list(endpoints)}})
    if default_listen and not d.get("listen", {}).get("endpoints"):
        d = merge(d, {"listen": {"endpoints": list(default_listen)}})
    for what in ("listen", "connect"):
        eps = d.get(what, {}).get("endpoints") or []
        if isinstance(eps, dict):  # Zenoh allows endpoints per mode
            eps = [e for v in eps.values() for e in (v or [])]
        for ep in eps:
            if not isinstance(ep, str):
                raise ConfigError(f"{file}: {what}/endpoints must be strings, got {ep!r}")
            check_endpoint(ep, what)
    return d


def build(d: dict[str, Any], file: str | None = None) -> zenoh.Config:
    """Merged settings -> a zenoh.Config (``file`` names them in an error)."""
    try:
        return zenoh.Config.from_json5(json.dumps(d))
    except Exception as e:
        first = str(e).split(" at /")[0].splitlines()[0] if str(e) else type(e).__name__
        raise ConfigError(f"{file or 'zenstage'}: Zenoh refuses this config ({first})") from None


def config(
    mode: str,
    listen: list[str] | None = None,
    connect: list[str] | None = None,
    file: str | None = None,
    default_listen: list[str] | None = None,
) -> zenoh.Config:
    """A Zenoh config for a ``mode`` ("router" or "client") session (see the module text)."""
    return build(settings(mode, listen, connect, file, default_listen), file)


def listens_openly(d: dict[str, Any]) -> list[str]:
    """The listen endpoints of merged settings that other hosts could reach."""
    eps = d.get("listen", {}).get("endpoints") or []
    if isinstance(eps, dict):
        eps = [e for v in eps.values() for e in (v or [])]
    return [e for e in eps if isinstance(e, str) and not is_loopback(e)]


def authenticates(d: dict[str, Any]) -> bool:
    """Whether merged settings make peers prove who they are (user/password, or mutual TLS)."""
    auth = d.get("transport", {}).get("auth", {})
    usrpwd = auth.get("usrpwd", {}) or {}
    tls = d.get("transport", {}).get("link", {}).get("tls", {}) or {}
    return bool(usrpwd.get("dictionary_file") or usrpwd.get("user")) or bool(tls.get("enable_mtls"))
