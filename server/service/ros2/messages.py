"""The ROS 2 messages of a robot's devices, as CDR bytes, and the Twist a ROS node commands.

Types, their RIHS01 hashes and CDR come from ``rosbags``' Jazzy typestore (a pure-Python
library, no ROS install). What a message holds is decided here, from the device server's own
data (``interfaces/``), so a ROS node sees what a Player client sees:

- ``nav_msgs/Odometry`` (``/<robot>/odom``): position2d's odometry estimate in
  ``<robot>/odom``, its velocity in ``<robot>/base_link``;
- ``sensor_msgs/LaserScan`` (``/<robot>/scan``): a laser (one sensor, many samples) as it is,
  in its own frame; a ring of single-sample sensors (sonar, IR) as a full-circle scan in
  ``base_link`` of :data:`RING_BINS` bins: each sensor's hit point, seen from the robot's
  centre, in the bin of its bearing; bins with no sensor NaN, a reading at the sensor's range
  +inf (REP 117: no return);
- ``sensor_msgs/Image`` (``/<robot>/image``): the camera's rgb8 image;
- ``tf2_msgs/TFMessage`` (``/tf``): odom -> base_link, base_link -> each scan's frame;
- ``rosgraph_msgs/Clock`` (``/clock``): sim time, for ``use_sim_time``.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np

from .formats import CDR_LE, RosType

ODOMETRY = "nav_msgs/msg/Odometry"
TWIST = "geometry_msgs/msg/Twist"
LASER_SCAN = "sensor_msgs/msg/LaserScan"
IMAGE = "sensor_msgs/msg/Image"
TF = "tf2_msgs/msg/TFMessage"
CLOCK = "rosgraph_msgs/msg/Clock"
STRING = "std_msgs/msg/String"
#: Chosen: bins of a sonar/IR ring's full-circle scan (1 degree each; a Pioneer's 16 sonars
#: face multiples of 10 degrees, so each keeps its own bin).
RING_BINS = 360
NS = 1_000_000_000


@cache
def typestore():
    """rosbags' ROS 2 Jazzy typestore, loaded on first use (only ``serve --ros2`` needs it)."""
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


@cache
def ros_type(name: str) -> RosType:
    """A type with its RIHS01 hash (REP 2011), as rosbags computes it from the definition."""
    return RosType(name, typestore().hash_rihs01(name))


def _t():
    return typestore().types


def stamp(sim_time: float):
    ns = int(round(sim_time * NS))
    return _t()["builtin_interfaces/msg/Time"](sec=ns // NS, nanosec=ns % NS)


def _header(sim_time: float, frame: str):
    return _t()["std_msgs/msg/Header"](stamp=stamp(sim_time), frame_id=frame)


def _quaternion(yaw: float):
    return _t()["geometry_msgs/msg/Quaternion"](
        x=0.0, y=0.0, z=math.sin(yaw / 2.0), w=math.cos(yaw / 2.0)
    )


def _vector(x: float, y: float, z: float):
    return _t()["geometry_msgs/msg/Vector3"](x=float(x), y=float(y), z=float(z))


def serialize(msg, type_name: str) -> bytes:
    return bytes(typestore().serialize_cdr(msg, type_name))


_NO_COVARIANCE = np.zeros(36)


def odometry(sim_time: float, frame: str, child: str, pose, vel) -> bytes:
    """``pose`` (x, y, yaw) in ``frame``, ``vel`` (vx, vy, yaw rate) in ``child``."""
    T = _t()
    p = T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=float(pose[0]), y=float(pose[1]), z=0.0),
        orientation=_quaternion(float(pose[2])),
    )
    tw = T["geometry_msgs/msg/Twist"](
        linear=_vector(vel[0], vel[1], 0.0), angular=_vector(0.0, 0.0, vel[2])
    )
    msg = T[ODOMETRY](
        header=_header(sim_time, frame),
        child_frame_id=child,
        pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=p, covariance=_NO_COVARIANCE),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=tw, covariance=_NO_COVARIANCE),
    )
    return serialize(msg, ODOMETRY)


def laser_scan(
    sim_time: float,
    frame: str,
    angle_min: float,
    angle_increment: float,
    range_min: float,
    range_max: float,
    ranges,
    intensities,
    scan_time: float,
) -> bytes:
    n = len(ranges)
    msg = _t()[LASER_SCAN](
        header=_header(sim_time, frame),
        angle_min=float(angle_min),
        angle_max=float(angle_min + angle_increment * max(n - 1, 0)),
        angle_increment=float(angle_increment),
        time_increment=0.0,
        scan_time=float(scan_time),
        range_min=float(range_min),
        range_max=float(range_max),
        ranges=np.asarray(ranges, dtype=np.float32),
        intensities=np.asarray(intensities, dtype=np.float32),
    )
    return serialize(msg, LASER_SCAN)


def image_rgb8(sim_time: float, frame: str, width: int, height: int, data: bytes) -> bytes:
    msg = _t()[IMAGE](
        header=_header(sim_time, frame),
        height=int(height),
        width=int(width),
        encoding="rgb8",
        is_bigendian=0,
        step=3 * int(width),
        data=np.frombuffer(data, dtype=np.uint8),
    )
    return serialize(msg, IMAGE)


def transforms(sim_time: float, frames) -> bytes:
    """``frames``: (parent, child, (x, y, yaw)) triples, one TransformStamped each."""
    T = _t()
    out = [
        T["geometry_msgs/msg/TransformStamped"](
            header=_header(sim_time, parent),
            child_frame_id=child,
            transform=T["geometry_msgs/msg/Transform"](
                translation=_vector(p[0], p[1], 0.0), rotation=_quaternion(float(p[2]))
            ),
        )
        for parent, child, p in frames
    ]
    return serialize(T[TF](transforms=out), TF)


def clock(sim_time: float) -> bytes:
    return serialize(_t()[CLOCK](clock=stamp(sim_time)), CLOCK)


def twist_command(payload: bytes) -> tuple[float, float, float]:
    """(vx, vy, yaw rate) of a Twist's CDR; ValueError (one line) for anything else."""
    if len(payload) < 4 or payload[:4] != CDR_LE:
        head = payload[:4].hex() or "nothing"
        raise ValueError(f"not little-endian CDR (header {head}, expected {CDR_LE.hex()})")
    try:
        msg = typestore().deserialize_cdr(payload, TWIST)
    except Exception as e:  # rosbags raises assorted errors for short or garbled bytes
        raise ValueError(f"not a {TWIST} ({type(e).__name__}: {e})") from None
    v = (float(msg.linear.x), float(msg.linear.y), float(msg.angular.z))
    if not all(math.isfinite(x) for x in v):
        raise ValueError(f"{TWIST} with a non-finite speed {v}")
    return v


def ring_scan(bearing: np.ndarray, dist: np.ndarray, at_max: np.ndarray) -> np.ndarray:
    """A sensor ring's readings as :data:`RING_BINS` ranges around the robot's centre.

    Per sensor: the ``bearing`` and ``dist`` of its hit point seen from the centre, and whether
    its reading is at the sensor's maximum. A bin holds its nearest point; bins with none are
    NaN; a reading at the maximum is +inf (no return), unless a real return shares its bin."""
    out = np.full(RING_BINS, np.nan, dtype=np.float32)
    width = 2.0 * math.pi / RING_BINS
    b = np.rint(np.remainder(np.asarray(bearing) + math.pi, 2.0 * math.pi) / width)
    v = np.where(at_max, np.inf, dist).astype(np.float32)
    np.fmin.at(out, b.astype(np.int64) % RING_BINS, v)  # fmin: NaN loses, the nearest wins
    return out
