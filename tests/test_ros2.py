"""ROS 2 over rmw_zenoh (issue 27): ``zenstage serve --ros2`` as a ROS 2 node sees it.

The end-to-end test is written from rmw_zenoh's published formats only (the issue's facts,
checked against rmw_zenoh_cpp's liveliness_utils.cpp and attachment_helpers.cpp), not from
zenstage's code: a plain Zenoh peer (as rmw_zenoh's nodes are) finds the liveliness tokens,
decodes /r0/odom with rosbags, publishes a Twist with an attachment on /r0/cmd_vel and sees the
robot move by the commanded amount. The unit tests hold zenstage's own formats module to the
same facts.
"""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest
import zenoh
import zenoh.ext as zext
from conftest import BOT_DEFINE
from rosbags.typesys import Stores, get_typestore
from serverfix import server_fixture, spawn_fixture  # noqa: F401  (the fixtures)
from zenstage.server.service.ros2 import formats, messages

#: REP 2011 hashes from ROS 2 Jazzy (the issue's three)
JAZZY = {
    "nav_msgs/msg/Odometry": (
        "RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0"
    ),
    "geometry_msgs/msg/Twist": (
        "RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a"
    ),
    "std_msgs/msg/String": (
        "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"
    ),
}
TS = get_typestore(Stores.ROS2_JAZZY)
DOMAIN = 7
WAIT_S = 20.0  # every wait below has this bound: nothing can hang

WORLD = (
    BOT_DEFINE
    + """
define cam camera ( resolution [16 12] fov [60 45] range [0.05 8] )
define laser ranger ( sensor ( range [0 8] fov 180 samples 31 ) )
resolution 0.02
interval_sim 100
window ( size [400 400] )
wall ( name "east" size [0.2 20 1] pose [6 0 0 0] )
bot ( name "r0" pose [0 0 0 0] laser ( pose [0.1 0 0 0] ) cam ( ) )
"""
)


def test_rihs01_hashes_are_jazzy_s():
    for name, want in JAZZY.items():
        assert messages.ros_type(name).hash == want


def test_formats_match_rmw_zenoh():
    odom = messages.ros_type("nav_msgs/msg/Odometry")
    assert formats.data_key(0, "/r0/odom", odom) == (
        "0/r0/odom/nav_msgs::msg::dds_::Odometry_/" + JAZZY["nav_msgs/msg/Odometry"]
    )
    k = formats.parse_data_key(formats.data_key(3, "/a/b/c", odom))
    assert (k.domain, k.topic, k.type_name, k.type_hash) == (3, "/a/b/c", odom.name, odom.hash)
    assert formats.node_token(0, "abc", 0, "zenstage") == "@ros2_lv/0/abc/0/0/NN/%/%/zenstage"
    tok = formats.entity_token(
        0, "abc", 0, 4, "MP", "zenstage", "/r0/odom", odom, formats.qos_string(10)
    )
    assert tok == (
        "@ros2_lv/0/abc/0/4/MP/%/%/zenstage/%r0%odom/"
        f"nav_msgs::msg::dds_::Odometry_/{odom.hash}/::,10:,:,:,,"
    )
    t = formats.parse_token(tok)
    assert (t.kind, t.topic, t.node, t.namespace, t.qos) == (
        "MP",
        "/r0/odom",
        "zenstage",
        "/",
        "::,10:,:,:,,",
    )
    assert formats.qos_string(42) == "::,:,:,:,,"  # rmw_zenoh's default depth is left out
    assert formats.qos_string(5, best_effort=True) == "2::,5:,:,:,,"
    gid = formats.gid(tok)
    assert len(gid) == 16 and gid == formats.gid(tok) and gid != formats.gid(tok + "x")
    att = formats.attachment(5, 1_700_000_000_000_000_000, gid)
    # zenoh-ext's own serializer agrees: i64, i64, then a 16-element sequence
    want = zext.z_serialize((zext.Int64(5), zext.Int64(1_700_000_000_000_000_000), gid))
    assert att == want.to_bytes()
    a = formats.parse_attachment(att)
    assert (a.sequence_number, a.source_timestamp, a.source_gid) == (
        5,
        1_700_000_000_000_000_000,
        gid,
    )
    for bad in (b"", att[:-1], att + b"\x00"):
        with pytest.raises(formats.FormatError):
            formats.parse_attachment(bad)
    for bad in ("0/r0", "x/r0/odom/T/H", "0/r0/odom/NotDds/H"):
        with pytest.raises(formats.FormatError):
            formats.parse_data_key(bad)
    with pytest.raises(formats.FormatError, match="0-232"):
        formats.data_key(233, "/r0/odom", odom)


def test_ring_scan_bins_and_no_return():
    r = messages.ring_scan(
        np.array([0.0, math.pi / 2, math.pi, 0.001, -0.5 * math.pi]),
        np.array([1.0, 2.0, 5.0, 3.0, 5.0]),
        np.array([False, False, True, False, True]),
    )
    assert len(r) == messages.RING_BINS
    assert r[180] == 1.0 and r[270] == 2.0 and math.isinf(r[0]) and math.isinf(r[90])
    assert sum(not math.isnan(x) for x in r) == 4  # two points in bin 180: the nearest stays


def test_twist_command_rejects_garbage():
    good = bytes(TS.serialize_cdr(_twist(0.1, 0.0, 0.2), "geometry_msgs/msg/Twist"))
    assert messages.twist_command(good) == pytest.approx((0.1, 0.0, 0.2))
    for bad in (b"", b"\x00\x01\x00\x00\x01", b"\x00\x00\x00\x00" + good[4:], good[:20]):
        with pytest.raises(ValueError):
            messages.twist_command(bad)


# -- end to end: a plain Zenoh peer, from the formats only ---------------------------------
def _twist(vx: float, vy: float, wz: float):
    V = TS.types["geometry_msgs/msg/Vector3"]
    return TS.types["geometry_msgs/msg/Twist"](
        linear=V(x=vx, y=vy, z=0.0), angular=V(x=0.0, y=0.0, z=wz)
    )


def _peer(endpoint: str) -> zenoh.Session:
    """A session as rmw_zenoh opens one: a peer, multicast off, connected to the router."""
    cfg = zenoh.Config()
    cfg.insert_json5("mode", '"peer"')
    cfg.insert_json5("connect/endpoints", f'["{endpoint}"]')
    cfg.insert_json5("scouting/multicast/enabled", "false")
    return zenoh.open(cfg)


def _wait(cond, what: str, proc=None) -> None:
    deadline = time.monotonic() + WAIT_S
    while not cond():
        assert time.monotonic() < deadline, f"timed out waiting for {what}" + (
            f"\n{proc.output()}" if proc else ""
        )
        time.sleep(0.02)


def _yaw(q) -> float:
    return 2.0 * math.atan2(q.z, q.w)


def test_a_ros2_node_sees_and_drives_the_robot(server, write_world):
    srv = server(write_world(WORLD), "--ros2", "--speedup", "2", "--ros-domain-id", str(DOMAIN))
    port = srv.endpoint.rsplit(":", 1)[1]
    s = _peer(f"tcp/localhost:{port}")  # rmw_zenoh connects to localhost
    tokens: set[str] = set()
    odoms: list[tuple] = []  # (stamp s, x, y, yaw, attachment fields)
    got: dict[str, bytes] = {}
    lock = threading.Lock()
    odom_hash = JAZZY["nav_msgs/msg/Odometry"]
    twist_hash = JAZZY["geometry_msgs/msg/Twist"]

    def on_token(sample):
        with lock:
            tokens.add(str(sample.key_expr))

    def on_odom(sample):
        msg = TS.deserialize_cdr(sample.payload.to_bytes(), "nav_msgs/msg/Odometry")
        seq, ts, gid = zext.z_deserialize(tuple[zext.Int64, zext.Int64, bytes], sample.attachment)
        p = msg.pose.pose
        with lock:
            odoms.append(
                (
                    msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9,
                    p.position.x,
                    p.position.y,
                    _yaw(p.orientation),
                    seq,
                    ts,
                    gid,
                    msg.header.frame_id,
                    msg.child_frame_id,
                )
            )

    def on_any(sample):
        with lock:
            got[str(sample.key_expr)] = sample.payload.to_bytes()

    subs = [
        s.liveliness().declare_subscriber(f"@ros2_lv/{DOMAIN}/**", on_token, history=True),
        s.declare_subscriber(
            f"{DOMAIN}/r0/odom/nav_msgs::msg::dds_::Odometry_/{odom_hash}", on_odom
        ),
        s.declare_subscriber(f"{DOMAIN}/**", on_any),
    ]
    try:
        # discovery: the node, its publisher of /r0/odom and its subscription of /r0/cmd_vel
        def token(kind: str, topic: str | None = None):
            with lock:
                for t in tokens:
                    c = t.split("/")
                    if (
                        c[0] == "@ros2_lv"
                        and c[1] == str(DOMAIN)
                        and c[5] == kind
                        and (topic is None or c[9] == topic.replace("/", "%"))
                    ):
                        return c
            return None

        _wait(lambda: token("MS", "/r0/cmd_vel") is not None, "the tokens", srv.proc)
        node = token("NN")
        assert node is not None and node[8] == "zenstage" and node[7] == "%"
        pub = token("MP", "/r0/odom")
        assert pub[10:12] == ["nav_msgs::msg::dds_::Odometry_", odom_hash]
        sub = token("MS", "/r0/cmd_vel")
        assert sub[10:12] == ["geometry_msgs::msg::dds_::Twist_", twist_hash]
        assert pub[2] == node[2] == sub[2] and pub[3] == node[3]  # one session, one node

        # odometry arrives, with rmw_zenoh's attachment: sequence numbers count up by one
        _wait(lambda: len(odoms) >= 3, "odometry", srv.proc)
        with lock:
            first = list(odoms)
        assert [o[4] for o in first] == list(range(first[0][4], first[0][4] + len(first)))
        assert all(len(o[6]) == 16 and abs(o[5] - time.time_ns()) < 60e9 for o in first)
        assert first[0][7:9] == ("r0/odom", "r0/base_link")
        assert first[-1][1] == pytest.approx(0.0)  # the robot stands where the world put it

        # /clock, /tf, the laser and the camera decode as their types
        def keyed(topic: str, dds: str) -> bytes | None:
            with lock:
                for k, v in got.items():
                    c = k.split("/")
                    if "/".join(c[1:-2]) == topic and c[-2] == dds:
                        return v
            return None

        _wait(
            lambda: keyed("r0/image", "sensor_msgs::msg::dds_::Image_") is not None,
            "an image",
            srv.proc,
        )
        img = TS.deserialize_cdr(
            keyed("r0/image", "sensor_msgs::msg::dds_::Image_"), "sensor_msgs/msg/Image"
        )
        assert (img.width, img.height, img.encoding, len(img.data)) == (16, 12, "rgb8", 576)
        scan = TS.deserialize_cdr(
            keyed("r0/scan", "sensor_msgs::msg::dds_::LaserScan_"), "sensor_msgs/msg/LaserScan"
        )
        assert len(scan.ranges) == 31 and scan.header.frame_id == "r0/scan"
        assert scan.angle_min == pytest.approx(-math.pi / 2)
        assert scan.ranges[15] == pytest.approx(5.9 - 0.1, abs=0.03)  # the wall ahead
        tf = TS.deserialize_cdr(
            keyed("tf", "tf2_msgs::msg::dds_::TFMessage_"), "tf2_msgs/msg/TFMessage"
        )
        assert ("r0/odom", "r0/base_link") in {
            (t.header.frame_id, t.child_frame_id) for t in tf.transforms
        }
        clock = TS.deserialize_cdr(
            keyed("clock", "rosgraph_msgs::msg::dds_::Clock_"), "rosgraph_msgs/msg/Clock"
        )
        assert clock.clock.sec >= 0

        # drive: a Twist with an attachment, as a ROS 2 publisher sends it
        v, w = 0.3, 0.4
        twist = bytes(TS.serialize_cdr(_twist(v, 0.0, w), "geometry_msgs/msg/Twist"))
        assert twist[:4] == b"\x00\x01\x00\x00"
        gid = bytes(range(16))
        att = zext.z_serialize((zext.Int64(1), zext.Int64(time.time_ns()), gid))
        cmd_key = f"{DOMAIN}/r0/cmd_vel/geometry_msgs::msg::dds_::Twist_/{twist_hash}"
        s.put(cmd_key, twist, attachment=att)
        with lock:
            n0 = len(odoms)

        def moving() -> bool:
            with lock:
                return len(odoms) > n0 + 5 and odoms[-5][1] > first[-1][1] + 1e-6

        _wait(moving, "the robot to move", srv.proc)
        with lock:
            tail = odoms[-4:]
        for (t0, x0, y0, a0, *_), (t1, x1, y1, a1, *_) in zip(tail, tail[1:], strict=False):
            dt = t1 - t0
            assert dt == pytest.approx(0.1, abs=1e-6)
            assert math.hypot(x1 - x0, y1 - y0) / dt == pytest.approx(v, rel=1e-3)
            assert math.remainder(a1 - a0, math.tau) / dt == pytest.approx(w, rel=1e-3)

        # bad ROS input: one warning line each, and the simulation goes on
        garbage_key = cmd_key
        string_hash = JAZZY["std_msgs/msg/String"]
        string_key = f"{DOMAIN}/r0/cmd_vel/std_msgs::msg::dds_::String_/{string_hash}"
        string = bytes(
            TS.serialize_cdr(TS.types["std_msgs/msg/String"](data="go"), "std_msgs/msg/String")
        )
        for _ in range(3):
            s.put(garbage_key, b"\x00\x01\x00\x00\xff")
            s.put(string_key, string, attachment=att)
        with lock:
            n1 = len(odoms)
        _wait(lambda: sum("ROS 2" in line for line in srv.proc.err) >= 2, "warnings", srv.proc)
        _wait(lambda: len(odoms) > n1 + 3, "odometry after bad input", srv.proc)
        time.sleep(0.3)
        warnings = [line for line in srv.proc.err if "ROS 2" in line]
        assert len(warnings) == 2, warnings
        assert any("String" in line and "Twist" in line for line in warnings)
        assert all(line.count("\n") == 0 and "Traceback" not in line for line in srv.proc.err)
        assert srv.proc.alive()
        with lock:  # the last good command still drives it
            t0, x0, y0 = odoms[-2][:3]
            t1, x1, y1 = odoms[-1][:3]
        assert math.hypot(x1 - x0, y1 - y0) / (t1 - t0) == pytest.approx(v, rel=1e-3)
    finally:
        for x in subs:
            x.undeclare()
        s.close()


@pytest.mark.slow
def test_beside_a_router_and_recorded_as_a_rosbag(server, spawn, tmp_path, write_world):
    """zenstage connects to a router on 7447's role (rmw_zenohd's) instead of holding it; a
    ROS 2 peer of that router sees the topics, and ``record --ros2`` through the same router
    writes a rosbag2 folder that rosbags and mcap-ros2-support both read."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.rosbag2 import Reader
    from serverfix import ZENSTAGE, free_port

    port = free_port()
    cfg = zenoh.Config()
    cfg.insert_json5("mode", '"router"')
    cfg.insert_json5("listen/endpoints", f'["tcp/127.0.0.1:{port}"]')
    cfg.insert_json5("scouting/multicast/enabled", "false")
    router = zenoh.open(cfg)  # what rmw_zenohd is: a plain Zenoh router
    try:
        bag = tmp_path / "run_bag"
        rec = spawn(
            [*ZENSTAGE, "record", "--ros2", "--connect", f"tcp/127.0.0.1:{port}", "-o", str(bag)]
        )
        assert rec.wait_line("recording ROS 2 domain 0", WAIT_S), rec.output()
        srv = server(
            write_world(WORLD),
            "--ros2",
            "--speedup",
            "10",
            "--quit-time",
            "20",
            "--connect",
            f"tcp/127.0.0.1:{port}",
        )
        assert rec.wait(60) == 0, rec.output()  # it stops at the episode's end by itself
        assert "ROS 2 topics" in rec.out[-1]
        assert srv.proc.wait(30) == 0  # free-running: the server quit at quit_time
    finally:
        router.close()
    with Reader(bag) as r:
        topics = {c.topic: c for c in r.connections}
        assert {"/r0/odom", "/r0/scan", "/r0/image", "/tf", "/clock"} <= set(topics)
        assert topics["/r0/odom"].msgtype == "nav_msgs/msg/Odometry"
        stamps = []
        for c, t, raw in r.messages(connections=[topics["/r0/odom"]]):
            msg = TS.deserialize_cdr(raw, c.msgtype)
            stamps.append((t, msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec))
    assert len(stamps) > 10
    assert all(t == s for t, s in stamps)  # each message at the sim time of its step
    assert stamps[-1][1] == pytest.approx(20e9, abs=0.2e9)
    mcaps = list(bag.glob("*.mcap"))
    assert len(mcaps) == 1
    with open(mcaps[0], "rb") as fh:  # mcap-ros2-support decodes from the schemas alone
        decoded = make_reader(fh, decoder_factories=[DecoderFactory()]).iter_decoded_messages()
        seen = {ch.topic: (sc.name, sc.encoding, msg) for sc, ch, _, msg in decoded}
    name, encoding, odom = seen["/r0/odom"]
    assert (name, encoding, odom.header.frame_id) == ("nav_msgs/msg/Odometry", "ros2msg", "r0/odom")
    assert seen["/r0/image"][2].width == 16
    again = spawn([*ZENSTAGE, "record", "--ros2", "-o", str(bag), "--duration", "1"])
    assert again.wait(30) == 2 and "already exists" in again.output()


def test_lockstep_ros_topics_follow_the_native_clock(server, write_world):
    """``--ros2 --sync``: the clock moves only while a native lockstep client holds it; each of
    its steps is one odometry sample on ROS 2, stamped with that step's sim time."""
    from zenstage.proxies import PlayerClient, Position2dProxy

    srv = server(write_world(WORLD), "--ros2", "--sync")
    s = _peer(srv.endpoint)
    stamps: list[int] = []
    lock = threading.Lock()

    def on_odom(sample):
        msg = TS.deserialize_cdr(sample.payload.to_bytes(), "nav_msgs/msg/Odometry")
        with lock:
            stamps.append(msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec)

    sub = s.declare_subscriber(
        f"0/r0/odom/nav_msgs::msg::dds_::Odometry_/{JAZZY['nav_msgs/msg/Odometry']}", on_odom
    )
    clients: list = []
    try:
        time.sleep(1.0)
        with lock:
            assert stamps == []  # no native client: the clock stands still
        c = PlayerClient(connect=srv.endpoint, timeout=WAIT_S)
        c.SetReadTimeout(WAIT_S)
        Position2dProxy(c)
        for _ in range(6):
            c.Read()
        clients.append(c)
        # step 0 was published before anyone listened; the client's reads moved it to step 5
        _wait(lambda: len(stamps) >= 5, "five steps on ROS 2", srv.proc)
        time.sleep(0.5)  # the client holds the clock at step 5 until its next Read
        with lock:
            assert stamps == [k * 100_000_000 for k in range(1, 6)]  # interval_sim 100 ms
    finally:
        for c in clients:
            c.close()
        sub.undeclare()
        s.close()
