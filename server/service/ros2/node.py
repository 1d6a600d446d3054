"""A served world as one ROS 2 node on rmw_zenoh: its robots' topics on the server's own
Zenoh session, published in the same step as the native keys (``zenstage serve --ros2``).

The node (``/zenstage`` by default) shows itself, each publisher and each subscription by
rmw_zenoh's liveliness tokens, so ``ros2 node list`` and ``ros2 topic list`` see it. Per robot:
``/<robot>/odom``, ``/<robot>/scan`` (``scan_<k>`` for its k-th ranger), ``/<robot>/image``
(``image_<k>``), and the ``/<robot>/cmd_vel`` subscription; for the world: ``/tf`` and
``/clock``. A topic nobody subscribes to costs nothing a step (Zenoh matching status).

Every ROS input is untrusted: a sample that is not a Twist (a wrong type on ``cmd_vel``,
a malformed CDR payload) is handed to the server's ``drop`` (one warning line per source,
then counted) and the simulation goes on.
"""

from __future__ import annotations

import contextlib
import math
import re
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import zenoh

from ...sim import geometry
from ..interfaces import camera, position2d
from . import formats as f
from . import messages as m

#: Chosen: keep-last depth offered in every token (ROS 2's default profile's)
DEPTH = 10
#: Chosen: the node's name (stage_ros2's is "stage")
NODE_NAME = "zenstage"


@dataclass
class Ros2Options:
    domain: int = 0
    node: str = NODE_NAME


@dataclass
class Topic:
    """One publisher: its key, token, GID, sequence number and whether anyone listens."""

    name: str
    type: f.RosType
    key: str
    publisher: zenoh.Publisher
    gid: bytes
    token: str
    seq: int = 0
    matching: bool = False

    def put(self, payload: bytes) -> None:
        self.seq += 1
        att = f.attachment(self.seq, time.time_ns(), self.gid)
        self.publisher.put(payload, attachment=att)


@dataclass
class Scan:
    device: object
    topic: Topic
    frame: str
    #: a laser: its pose on the robot; a ring: each sensor's pose on the robot, (n, 3)
    poses: np.ndarray
    laser: bool
    fov: float
    range_min: float
    #: each sensor's range maximum (a reading there is no return), and how far off the centre
    #: the farthest sensor sits (a ring's scan reaches that much beyond range_max)
    maxima: np.ndarray
    reach: float

    @property
    def range_max(self) -> float:
        return float(self.maxima.max())


@dataclass
class RobotTopics:
    robot: str
    ns: str  # the robot's name as a ROS name
    base: object  # its position2d device
    odom: Topic
    scans: list[Scan] = field(default_factory=list)
    #: (camera device, topic, frame, pose on the robot)
    images: list[tuple[object, Topic, str, tuple]] = field(default_factory=list)

    @property
    def odom_frame(self) -> str:
        return f"{self.ns}/odom"

    @property
    def base_frame(self) -> str:
        return f"{self.ns}/base_link"

    def sensor_frames(self) -> list[tuple[str, str, tuple]]:
        """The robot's fixed transforms: base_link -> each laser's and camera's frame."""
        lasers = [(self.base_frame, s.frame, tuple(s.poses[0])) for s in self.scans if s.laser]
        return lasers + [(self.base_frame, frame, rel) for _, _, frame, rel in self.images]


def ros_name(robot: str) -> str:
    """A robot's name as a ROS name chunk: letters, digits and _ (not a digit first)."""
    name = re.sub(r"[^A-Za-z0-9_]", "_", robot)
    return name if name and not name[0].isdigit() else "_" + name


def open_node(
    session: zenoh.Session, dev, lock, drop: Callable[[str, str], None], opts: Ros2Options
) -> RosNode:
    """A RosNode; ValueError (one line) if the ros2 extra is missing or a name cannot be one."""
    try:
        return RosNode(session, dev, lock, drop, opts)
    except ImportError as e:
        raise ValueError(
            f"--ros2 needs the ros2 extra ({e.name} is missing): pip install 'zenstage[ros2]'"
        ) from None


class RosNode:
    """The ROS 2 face of a DeviceServer on ``session``; :meth:`publish` runs under ``lock``."""

    def __init__(
        self, session: zenoh.Session, dev, lock, drop: Callable[[str, str], None], opts: Ros2Options
    ) -> None:
        self.session, self.dev, self.lock, self.drop = session, dev, lock, drop
        self.opts = opts
        self.domain = f.check_domain(opts.domain)
        self.zid = str(session.info.zid())
        self._next_id = 1  # entity ids after the node's own (0)
        self._tokens = [
            session.liveliness().declare_token(f.node_token(self.domain, self.zid, 0, opts.node))
        ]
        self._listeners = []
        self.topics: list[Topic] = []
        self.robots: list[RobotTopics] = []
        seen: dict[str, str] = {}
        w = dev.world
        for robot, devs in dev.by_robot.items():
            ns = ros_name(robot)
            if ns in seen:
                raise ValueError(f'robots "{seen[ns]}" and "{robot}" are both /{ns} as ROS 2 names')
            seen[ns] = robot
            base = next(d for d in devs if d.interface == "position2d")
            rt = RobotTopics(robot, ns, base, self._publisher(f"/{ns}/odom", m.ODOMETRY))
            rpose = w.global_pose(base.model)
            rangers = [d for d in devs if d.interface == "ranger"]
            for k, d in enumerate(rangers):
                if not d.model.sensors or any(s.lookup is not None for s in d.model.sensors):
                    continue  # raw values of a lookup table (the e-puck's IR) are not metres
                rel = position2d.in_frame(rpose, w.global_pose(d.model))
                poses = np.array(
                    [
                        geometry.compose(rel, (s.pose[0], s.pose[1], s.pose[3]))
                        for s in d.model.sensors
                    ],
                    dtype=float,
                )
                laser = len(d.model.sensors) == 1 and d.model.sensors[0].samples > 1
                suffix = "" if k == 0 else f"_{k}"
                s0 = d.model.sensors[0]
                rt.scans.append(
                    Scan(
                        d,
                        self._publisher(f"/{ns}/scan{suffix}", m.LASER_SCAN),
                        f"{ns}/scan{suffix}" if laser else f"{ns}/base_link",
                        poses,
                        laser,
                        s0.fov,
                        min(s.range_min for s in d.model.sensors),
                        np.array([s.range_max for s in d.model.sensors]),
                        float(np.max(np.hypot(poses[:, 0], poses[:, 1]))),
                    )
                )
            cams = [d for d in devs if d.interface == "camera"]
            for k, d in enumerate(cams):
                suffix = "" if k == 0 else f"_{k}"
                rel = position2d.in_frame(rpose, w.global_pose(d.model))
                rt.images.append(
                    (
                        d,
                        self._publisher(f"/{ns}/image{suffix}", m.IMAGE),
                        f"{ns}/camera{suffix}",
                        rel,
                    )
                )
            self._subscription(f"/{ns}/cmd_vel", m.TWIST, base)
            self.robots.append(rt)
        #: every robot's (odom frame, base frame, sensor frames), made once for each step's /tf
        self._frames = [(rt.odom_frame, rt.base_frame, rt.sensor_frames()) for rt in self.robots]
        self.tf = self._publisher("/tf", m.TF)
        self.clock = self._publisher("/clock", m.CLOCK)

    # -- entities ---------------------------------------------------------------------------
    def _entity(self, kind: str, topic: str, t: f.RosType) -> str:
        token = f.entity_token(
            self.domain,
            self.zid,
            0,
            self._next_id,
            kind,
            self.opts.node,
            topic,
            t,
            f.qos_string(DEPTH),
        )
        self._next_id += 1
        self._tokens.append(self.session.liveliness().declare_token(token))
        return token

    def _publisher(self, topic: str, type_name: str) -> Topic:
        t = m.ros_type(type_name)
        key = f.data_key(self.domain, topic, t)
        token = self._entity(f.PUBLISHER, topic, t)
        pub = self.session.declare_publisher(key, congestion_control=zenoh.CongestionControl.DROP)
        tp = Topic(topic, t, key, pub, f.gid(token), token)
        tp.matching = pub.matching_status.matching

        def on_status(status: zenoh.MatchingStatus) -> None:
            tp.matching = status.matching

        self._listeners.append(pub.declare_matching_listener(on_status))
        self.topics.append(tp)
        return tp

    def _subscription(self, topic: str, type_name: str, base) -> None:
        t = m.ros_type(type_name)
        self._entity(f.SUBSCRIPTION, topic, t)
        # any type and hash: a sample of the wrong type is dropped with a warning, not unheard
        key = f"{self.domain}/{topic.strip('/')}/*/*"
        self._listeners.append(
            self.session.declare_subscriber(key, lambda s: self._on_cmd_vel(s, base, t))
        )

    # -- input ------------------------------------------------------------------------------
    def _on_cmd_vel(self, sample: zenoh.Sample, base, want: f.RosType) -> None:
        key = str(sample.key_expr)
        try:
            k = f.parse_data_key(key)
            if k.type_name != want.name:
                raise ValueError(f"{k.type_name} on a {want.name} topic")
            if k.type_hash not in (want.hash, f.NO_TYPE_HASH):
                raise ValueError(f"type hash {k.type_hash}, expected {want.hash}")
            vx, vy, va = m.twist_command(sample.payload.to_bytes())
            with self.lock:
                position2d.command(self.dev, base, {"vel": [vx, vy, va]}, key)
        except Exception as e:  # never die of input
            self.drop(f"ROS 2 {key}", str(e) or type(e).__name__)

    # -- output (each step, the lock held) --------------------------------------------------
    def publish(self) -> None:
        w = self.dev.world
        t = w.time
        if self.clock.matching:
            self.clock.put(m.clock(t))
        frames = []
        want_tf = self.tf.matching
        for rt, (odom, base, fixed) in zip(self.robots, self._frames, strict=True):
            if want_tf or rt.odom.matching:
                data = position2d.data(self.dev, rt.base)
                if rt.odom.matching:
                    rt.odom.put(m.odometry(t, odom, base, data["pos"], data["vel"]))
                if want_tf:
                    frames.append((odom, base, data["pos"]))
                    frames += fixed
            for s in rt.scans:
                if s.topic.matching:
                    s.topic.put(self._scan(t, s, w))
            for d, topic, frame, _ in rt.images:
                if topic.matching:
                    img = camera.data(self.dev, d)
                    topic.put(m.image_rgb8(t, frame, img["width"], img["height"], img["image"]))
        if want_tf:
            self.tf.put(m.transforms(t, frames))

    def _scan(self, t: float, s: Scan, w) -> bytes:
        r = w.reading(s.device.model)
        scan_time = w.interval_sim
        if s.laser:
            n = len(r.ranges)
            inc = s.fov / (n - 1)
            return m.laser_scan(
                t,
                s.frame,
                -s.fov / 2.0,
                inc,
                s.range_min,
                s.range_max,
                r.ranges,
                r.intensities,
                scan_time,
            )
        d = np.asarray(r.ranges, dtype=float)
        ok = np.isfinite(d)
        x, y, a = s.poses[ok, 0], s.poses[ok, 1], s.poses[ok, 2]
        hx, hy = x + d[ok] * np.cos(a), y + d[ok] * np.sin(a)
        ring = m.ring_scan(np.arctan2(hy, hx), np.hypot(hx, hy), d[ok] >= s.maxima[ok])
        return m.laser_scan(
            t,
            s.frame,
            -math.pi,
            2 * math.pi / m.RING_BINS,
            0.0,
            s.range_max + s.reach,
            ring,
            [],
            scan_time,
        )

    def close(self) -> None:
        for x in [*self._listeners, *self._tokens, *(tp.publisher for tp in self.topics)]:
            with contextlib.suppress(Exception):  # a session already closed
                x.undeclare()

    def describe(self) -> list[str]:
        """What ``zenstage serve`` prints: the node, its topics (robot by robot for a few)."""
        head = f"ROS 2 node /{self.opts.node} on domain {self.domain}"
        if len(self.robots) > 4:
            per = sorted({tp.name.split("/", 2)[2] for tp in self.topics if tp.name.count("/") > 1})
            return [
                f"{head}: each of {len(self.robots)} robots /<robot>/{{{','.join(per)}}} and "
                "/<robot>/cmd_vel (subscribed); /tf, /clock"
            ]
        lines = [f"{head}: /tf, /clock"]
        for rt in self.robots:
            pubs = [
                rt.odom.name,
                *(s.topic.name for s in rt.scans),
                *(tp.name for _, tp, _, _ in rt.images),
            ]
            lines.append(f"  {rt.robot}: publishes {', '.join(pubs)}; subscribes /{rt.ns}/cmd_vel")
        return lines
