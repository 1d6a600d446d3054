"""Malformed payloads for fuzzing a zenstage server: every kind of wrong a peer can send.

Each generator takes a seeded ``random.Random`` so a failing fuzz run repeats exactly.
"""

from __future__ import annotations

import math
import random

import msgpack
from zenstage.proxies import wire


def _bad_values(rng: random.Random) -> list:
    return [
        None,
        True,
        "abc",
        "",
        b"\x00\xff",
        [],
        {},
        [1],
        [1, 2],
        [1, 2, 3, 4],
        ["a", "b", "c"],
        [True, False, True],
        [math.nan, 0.0, 0.0],
        [0.0, math.inf, 0.0],
        [-math.inf, 0.0, 0.0],
        [[1], [2], [3]],
        2**63 - 1,
        -(2**63),
        2**64 - 1,
        1e308,
        -1e308,
        math.nan,
        math.inf,
        rng.random(),
        -rng.randint(1, 10**9),
    ]


def check_reply(reply, key: str) -> None:
    """A fuzzed request's answer: a msgpack map, or one line of error naming the request."""
    if reply.ok is not None:
        assert isinstance(wire.unpack(reply.ok.payload.to_bytes(), key), dict)
        return
    msg = wire.unpack(reply.err.payload.to_bytes(), key)["error"]
    assert msg and "\n" not in msg and "Traceback" not in msg, msg
    assert not msg.startswith("internal error"), msg


def fuzz_payload(rng: random.Random, key: str) -> bytes:
    """One random or malformed payload; never a well-formed request that changes the world."""
    kind = rng.randrange(8)
    bad = _bad_values(rng)
    if kind == 0:  # random bytes
        return rng.randbytes(rng.randrange(0, 64))
    if kind == 1:  # valid msgpack, not a map
        return msgpack.packb(rng.choice([None, 1, -5, "x", [1, 2], 3.5, b"raw", True]))
    if kind == 2:  # a map without or with a wrong schema version
        v = rng.choice([None, 0, wire.SCHEMA_VERSION - 1, 99, "1", 1.0001, [1], -1])
        m = {"vel": [0.1, 0.0, 0.0], "pos": [1.0, 1.0, 0.0], "seed": 1, "name": "r0"}
        if v is not None:
            m["v"] = v
        return msgpack.packb(m)
    if kind == 3:  # version 1 with wrong types, NaN, infinities, huge numbers
        field = rng.choice(
            [
                "vel",
                "pos",
                "wheels",
                "pose",
                "enable",
                "encoders",
                "seed",
                "name",
                "robot",
                "client",
            ]
        )
        m = {"v": wire.SCHEMA_VERSION, field: rng.choice(bad)}
        if key.endswith("/reset") and field == "seed":
            m["seed"] = rng.choice(["a", -1, -(2**63), 1.5, True, None, [1], math.nan])
        elif key.endswith("/reset"):
            m["seed"] = "not a seed"
        return msgpack.packb(m)
    if kind == 4:  # version 1 with fields missing or unknown
        m = {"v": wire.SCHEMA_VERSION, rng.choice(["zzz", "Vel", "", "x" * 100]): 1}
        if key.endswith("/reset"):
            m["seed"] = -7
        if key.endswith("/snapshot"):
            m.update(robot="r9", client="fuzz", sync=True)
        return msgpack.packb(m)
    if kind == 5:  # truncated msgpack
        full = msgpack.packb({"v": wire.SCHEMA_VERSION, "vel": [0.1, 0.2, 0.3], "pad": "p" * 20})
        return full[: rng.randrange(1, len(full))]
    if kind == 6:  # a map with non-string keys (msgpack allows them)
        return msgpack.packb({1: 2, "v": wire.SCHEMA_VERSION, (1, 2): 3}, strict_types=False)
    return b""  # empty


def ready_payload(rng: random.Random) -> bytes:
    """Malformed or impostor 'done with step k' messages (clients that never registered)."""
    cases = [
        {"v": wire.SCHEMA_VERSION},
        {"v": wire.SCHEMA_VERSION, "client": 5, "tick": 0, "cmds": []},
        {"v": wire.SCHEMA_VERSION, "client": "fuzz", "tick": "0", "cmds": []},
        {"v": wire.SCHEMA_VERSION, "client": "fuzz", "tick": 0, "cmds": "x"},
        {
            "v": wire.SCHEMA_VERSION,
            "client": f"fuzz{rng.randrange(100)}",
            "tick": rng.randrange(10**6),
            "cmds": [],
        },
        {"v": wire.SCHEMA_VERSION, "client": "fuzz", "tick": 2**63 - 1, "cmds": [[1, 2]]},
        {
            "v": wire.SCHEMA_VERSION,
            "client": "fuzz",
            "tick": 3,
            "cmds": [["s1/r0/position2d/0/cmd", 5]],
        },
        {
            "v": wire.SCHEMA_VERSION,
            "client": "fuzz",
            "tick": 3,
            "cmds": [["s1/r0/position2d/0/cmd", b"\x00"]],
        },
        {
            "v": wire.SCHEMA_VERSION,
            "client": "fuzz",
            "tick": 3,
            "cmds": [["s1/r0/position2d/0/cmd", wire.pack({"vel": [0.5, 0.0, 0.0]})]],
        },
        {"v": wire.SCHEMA_VERSION, "client": "fuzz", "tick": -1, "cmds": [["nonsense", b""]] * 50},
        {"v": wire.SCHEMA_VERSION + 1, "client": "fuzz", "tick": 0, "cmds": []},
    ]
    if rng.random() < 0.5:
        return msgpack.packb(rng.choice(cases))
    return fuzz_payload(rng, "ready")


PUT_KEYS = [
    "s1/r0/position2d/0/cmd",
    "s1/r0/diffwheels/0/cmd",  # no such device on a Pioneer
    "s1/r0/ranger/0/cmd",  # rangers take no commands
    "s1/r0/blobfinder/0/cmd",
    "s1/r0/position2d/7/cmd",
    "s1/r9/position2d/0/cmd",
    "s1/r0/laser/0/cmd",
    "s1/r0/position2d/x/cmd",
    "s1/sim/cmd",
    "s1/foo",
    "s1/r0",
    "s1/r0/position2d/0",
    "s1/r0/position2d/0/cmd/extra",
    "s1/r0/bogus/x/data",  # matches a client's data subscription, but no device
    "s1/alive/sync/fuzz",
    "s1/sim/req/reset",
    "s1/" + "k" * 200,
]
GET_KEYS = [
    "s1/r0/position2d/0/req/geom",
    "s1/r0/position2d/0/req/set_odom",
    "s1/r0/position2d/0/req/motor_power",
    "s1/r0/position2d/0/req/bogus",
    "s1/r0/ranger/0/req/config",
    "s1/r0/ranger/0/req/set_config",
    "s1/r0/ranger/0/req/power",
    "s1/r0/ranger/3/req/geom",
    "s1/r0/camera/0/req/geom",
    "s1/r9/position2d/0/req/geom",
    "s1/r0/warp/0/req/geom",
    "s1/sim/req/get_pose",
    "s1/sim/req/set_pose",
    "s1/sim/req/reset",
    "s1/sim/req/snapshot",
    "s1/sim/req/bogus",
    "s1/sim/req/devices",
    "s1/sim/req/episode",
]
