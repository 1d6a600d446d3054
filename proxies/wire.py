"""The wire contract between zenstage servers and clients: key expressions and msgpack schemas.

Both sides import this module and nothing else of each other. Every payload is a msgpack map
with ``"v": SCHEMA_VERSION``; arrays travel as little-endian float32 / uint8 bytes.

Keys (``<p>`` is the server's name, by default the world file's stem)::

    <p>/<robot>/<interface>/<index>/data     server -> clients, one sample per step
    <p>/<robot>/<interface>/<index>/cmd      clients -> server (applied at the next step)
    <p>/<robot>/<interface>/<index>/req/<r>  queryable: geometry, configuration, odometry...
    <p>/<robot>/bundle                       server -> clients: that robot's data + clock, per step
    <p>/sim/clock                            step, sim time, episode state
    <p>/<robot>/ready                        lockstep: "done with step k" (+ its commands for it)
    <p>/sim/req/<r>                          simulation: devices, poses, reset(seed), episode
    <p>/alive/server                         liveliness token of the server
    <p>/alive/sync/<client>                  liveliness token of a lockstep client
    <p>/alive/client/<client>                liveliness token of a passive client
"""

from __future__ import annotations

import functools
import math
import re
from dataclasses import dataclass
from typing import Any

import msgspec
import numpy as np

SCHEMA_VERSION = 2  # 2: bundle entries are maps, not packed messages; ready per robot
#: Largest payload a server accepts (bytes). Chosen: a 640x480 RGB image is 0.9 MB.
MAX_PAYLOAD = 4 * 1024 * 1024
DEFAULT_PORT = 7447
DEFAULT_HOST = "127.0.0.1"

#: An interface name in a key: a lowercase word (which interfaces a server serves is its
#: registry's business, ``server/service/interfaces``; a key for one it lacks is "no such device").
INTERFACE_NAME = re.compile(r"[a-z][a-z0-9_]*\Z")

# request names
REQ_GEOM = "geom"
REQ_CONFIG = "config"
REQ_SET_CONFIG = "set_config"
REQ_SET_ODOM = "set_odom"
REQ_MOTOR_POWER = "motor_power"
REQ_POWER = "power"
REQ_SET_ENCODERS = "set_encoders"
SIM_DEVICES = "devices"
SIM_GET_POSE = "get_pose"
SIM_SET_POSE = "set_pose"
SIM_RESET = "reset"
SIM_EPISODE = "episode"
SIM_SNAPSHOT = "snapshot"
SIM_SCENE = "scene"  # what a viewer draws once per layout: walls, goals, outlines, rays
SIM_STATS = "stats"  # the server's drops, tick and each lockstep client's last ready mark


class WireError(ValueError):
    """A payload that does not follow the schema; the message names what was expected."""


def endpoint(host: str = DEFAULT_HOST, port: int = DEFAULT_PORT) -> str:
    """Zenoh locator of a zenstage server (``tcp/HOST:PORT``)."""
    if host == "localhost":
        host = "127.0.0.1"
    return f"tcp/{host}:{port}"


def device_key(prefix: str, robot: str, interface: str, index: int, leaf: str) -> str:
    return f"{prefix}/{robot}/{interface}/{index}/{leaf}"


def request_key(prefix: str, robot: str, interface: str, index: int, req: str) -> str:
    return f"{prefix}/{robot}/{interface}/{index}/req/{req}"


def bundle_key(prefix: str, robot: str) -> str:
    """One message per robot and step with all its devices' data and the clock (what
    PlayerClient subscribes to: one delivery per step instead of one per device)."""
    return f"{prefix}/{robot}/bundle"


def clock_key(prefix: str) -> str:
    return f"{prefix}/sim/clock"


def ready_key(prefix: str, robot: str) -> str:
    """A lockstep client's "done with step k" for its robot, with that step's commands.

    Under the robot's own keys, so that an access-control rule on ``<p>/<robot>/**`` covers
    everything a client may send for that robot."""
    return f"{prefix}/{robot}/ready"


def sim_request_key(prefix: str, req: str) -> str:
    return f"{prefix}/sim/req/{req}"


def server_token(prefix: str) -> str:
    return f"{prefix}/alive/server"


def client_token(prefix: str, client: str, sync: bool) -> str:
    return f"{prefix}/alive/{'sync' if sync else 'client'}/{client}"


#: Key parts that are not robots: no robot may be called so.
RESERVED = ("sim", "alive")
#: What a key is (``Key.kind``).
K_DEVICE, K_BUNDLE, K_CLOCK, K_READY, K_SIM_REQUEST, K_TOKEN, K_OTHER = (
    "device",
    "bundle",
    "clock",
    "ready",
    "sim_request",
    "token",
    "other",
)


@dataclass(frozen=True)
class Key:
    """Any zenstage key, classified (see :func:`parse_key`)."""

    kind: str
    prefix: str
    robot: str | None = None  # device and bundle keys
    name: str | None = None  # a simulation request's name, a token's client (or "server")
    leaf: str | None = None  # a device key's last part: data, cmd, req


#: Chosen: how many parsed keys are kept. Both sides parse the same few keys every step (a
#: ready mark, a bundle); the bound keeps keys made up by hostile input from growing memory.
KEY_CACHE = 4096


@functools.lru_cache(maxsize=KEY_CACHE)
def parse_key(key: str) -> Key:
    """Which of the grammar's keys ``key`` is, without judging its device (see
    :func:`parse_device_key`). Cached: a ``Key`` is immutable, and a step parses the same
    keys as the last."""
    parts = key.split("/")
    n = len(parts)
    p = parts[0]
    if n == 2 and parts[1] == "bundle":
        return Key(K_OTHER, p)
    if n == 3 and parts[2] == "bundle" and parts[1] not in RESERVED:
        return Key(K_BUNDLE, p, robot=parts[1])
    if n == 3 and parts[1] == "sim" and parts[2] == "clock":
        return Key(K_CLOCK, p)
    if n == 3 and parts[2] == "ready" and parts[1] not in RESERVED:
        return Key(K_READY, p, robot=parts[1])
    if n == 4 and parts[1] == "sim" and parts[2] == "req":
        return Key(K_SIM_REQUEST, p, name=parts[3])
    if n == 3 and parts[1] == "alive" and parts[2] == "server":
        return Key(K_TOKEN, p, name="server")
    if n == 4 and parts[1] == "alive" and parts[2] in ("sync", "client"):
        return Key(K_TOKEN, p, name=parts[3])
    if n == 5 and parts[4] in ("data", "cmd"):
        return Key(K_DEVICE, p, robot=parts[1], leaf=parts[4])
    if n == 6 and parts[4] == "req":
        return Key(K_DEVICE, p, robot=parts[1], leaf="req")
    return Key(K_OTHER, p)


@dataclass(frozen=True)
class DeviceKey:
    """A parsed ``<p>/<robot>/<interface>/<index>/<leaf>[/<req>]`` key."""

    prefix: str
    robot: str
    interface: str
    index: int
    leaf: str
    req: str | None = None


def parse_device_key(key: str) -> DeviceKey:
    parts = key.split("/")
    if len(parts) not in (5, 6) or parts[-1 if len(parts) == 5 else -2] not in (
        "data",
        "cmd",
        "req",
    ):
        raise WireError(f"key {key!r}: expected <prefix>/<robot>/<interface>/<index>/<leaf>")
    if not INTERFACE_NAME.match(parts[2]):
        raise WireError(f"key {key!r}: {parts[2]!r} is not an interface name")
    try:
        index = int(parts[3])
    except ValueError:
        raise WireError(f"key {key!r}: device index must be an integer") from None
    if len(parts) == 6:
        if parts[4] != "req":
            raise WireError(f"key {key!r}: expected .../req/<request>")
        return DeviceKey(parts[0], parts[1], parts[2], index, "req", parts[5])
    return DeviceKey(parts[0], parts[1], parts[2], index, parts[4])


# ------------------------------------------------------------------------------------------
# Encoding
# ------------------------------------------------------------------------------------------
#: msgspec's msgpack codec: the same bytes as msgpack-python's ``packb(use_bin_type=True)``
#: (a test checks), three times faster each way, which the lockstep path pays every step.
def _numpy_scalar(obj: Any) -> Any:
    """numpy scalars as the Python numbers msgpack-python writes for them (float64 is a float)."""
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"cannot encode {type(obj).__name__}")


_ENCODE = msgspec.msgpack.Encoder(enc_hook=_numpy_scalar).encode
#: A message is a map of string keys, as msgpack-python's ``strict_map_key`` had it (msgspec
#: would otherwise take array keys as tuples, and a fuzzed ``{(1, 2): 3, "v": 1}`` would pass).
_DECODE = msgspec.msgpack.Decoder(dict[str, Any]).decode


def pack(msg: dict[str, Any]) -> bytes:
    """A schema message -> bytes (adds the version)."""
    return _ENCODE({"v": SCHEMA_VERSION, **msg})


def unpack(data: bytes | bytearray | memoryview | None, what: str = "payload") -> dict[str, Any]:
    """Bytes -> a schema message; anything else raises WireError naming what was wrong."""
    if data is None:
        return {"v": SCHEMA_VERSION}
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise WireError(f"{what}: expected bytes, got {type(data).__name__}")
    if len(data) > MAX_PAYLOAD:
        raise WireError(f"{what}: {len(data)} bytes is over the {MAX_PAYLOAD} byte limit")
    try:
        msg = _DECODE(data)
    except msgspec.ValidationError:
        raise WireError(f"{what}: expected a msgpack map with string keys") from None
    except Exception as e:  # msgspec.DecodeError, or a malformed extension type
        raise WireError(f"{what}: not msgpack ({type(e).__name__})") from None
    if not isinstance(msg, dict):
        raise WireError(f"{what}: expected a msgpack map, got {type(msg).__name__}")
    v = msg.get("v")
    if v != SCHEMA_VERSION:
        raise WireError(f"{what}: schema version {v!r}, expected {SCHEMA_VERSION}")
    return msg


#: The wire's float32, resolved once (a dtype spelt as a string is parsed on every call).
F32 = np.dtype("<f4")


def f32(a: np.ndarray | list[float]) -> bytes:
    if isinstance(a, np.ndarray):
        return a.astype(F32).tobytes()
    return np.asarray(a, dtype=F32).tobytes()


def check_f32(b: bytes, what: str = "array") -> bytes:
    """``b`` if it can be float32 bytes, else WireError (what :func:`from_f32` checks)."""
    if not isinstance(b, (bytes, bytearray)) or len(b) % 4:
        raise WireError(f"{what}: expected float32 bytes")
    return b


def from_f32(b: bytes, what: str = "array") -> np.ndarray:
    return np.frombuffer(check_f32(b, what), dtype=F32).astype(float)


def number(msg: dict, key: str, what: str) -> float:
    x = msg.get(key)
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise WireError(f"{what}: '{key}' must be a number")
    x = float(x)
    if not math.isfinite(x):
        raise WireError(f"{what}: '{key}' must be finite")
    return x


def numbers(msg: dict, key: str, n: int, what: str) -> list[float]:
    xs = msg.get(key)
    if not isinstance(xs, (list, tuple)) or len(xs) != n:
        raise WireError(f"{what}: '{key}' must be a list of {n} numbers")
    out = []
    for x in xs:
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
            raise WireError(f"{what}: '{key}' must be a list of {n} finite numbers")
        out.append(float(x))
    return out


#: Field order of a blob on the wire (Player's player_blobfinder_blob_t).
BLOB_FIELDS = ("id", "color", "area", "x", "y", "left", "right", "top", "bottom", "range")
