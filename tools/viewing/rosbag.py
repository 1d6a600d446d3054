"""``zenstage record --ros2``: the ROS 2 topics of a domain, as a rosbag2 folder in MCAP.

    zenstage record --ros2 [--ros-domain-id N] [--connect ENDPOINT] -o run_bag [--duration S]

A passive Zenoh client subscribes to every rmw_zenoh data key of the domain
(``<domain>/**``: zenstage's own topics and any ROS 2 node's, a teleop's ``cmd_vel`` too) and
writes each sample's CDR payload unchanged into ``run_bag/run_bag_0.mcap`` with its ROS 2
message definition as the channel's schema (``ros2msg``), plus rosbag2's ``metadata.yaml``, as
``ros2 bag record -s mcap`` does. So ``ros2 bag play run_bag``, Foxglove, ``rosbags`` and
``mcap-ros2-support`` open it. Types come from rosbags' Jazzy typestore; a topic of a type it
does not know, or with another type hash, is skipped with one line. Each message's time is the
sim time of the last ``/clock`` (ROS nodes under ``use_sim_time`` see the same), 0 before the
first. It stops at ``--duration``, when a zenstage server's episode ends, or at Ctrl-C, and
always closes the bag.
"""

from __future__ import annotations

import argparse
import threading
from pathlib import Path

from ...proxies import wire, zconfig
from ...server.service.ros2 import formats, messages
from .recording import RecordingError, open_session, payload_sim_ns, run_recorder, run_until

NS = 1_000_000_000


def record_ros2(
    connect: str,
    out: Path,
    domain: int = 0,
    duration: float | None = None,
    zenoh_config: str | None = None,
    stop: threading.Event | None = None,
    ready: threading.Event | None = None,
    timeout: float = 10.0,
    log=print,
) -> dict:
    """Record domain ``domain``'s ROS 2 topics into the rosbag2 folder ``out``; returns counts."""
    from rosbags.rosbag2 import Writer
    from rosbags.rosbag2.enums import StoragePlugin

    if out.exists():
        raise RecordingError(f"{out} already exists (a rosbag2 folder is always written new)")
    zconfig.check_endpoint(connect)
    cfg = zconfig.config("client", connect=[connect], file=zenoh_config)
    stop = stop or threading.Event()
    ts = messages.typestore()
    lock = threading.Lock()
    conns: dict[str, object] = {}
    skipped: set[str] = set()
    counts = {"messages": 0, "topics": 0}
    state = {"sim_ns": 0, "done": False, "closed": False}
    session = open_session(cfg, connect, timeout)
    writer = Writer(out, version=Writer.VERSION_LATEST, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    clock_type = messages.ros_type(messages.CLOCK)

    def connection(key: str):
        """The bag's connection of a data key (None: skipped, said once)."""
        if key in conns or key in skipped:
            return conns.get(key)
        why = None
        try:
            k = formats.parse_data_key(key)
            if k.type_name not in ts.types:
                why = f"{k.type_name} is not a ROS 2 Jazzy type rosbags knows"
            elif k.type_hash not in (ts.hash_rihs01(k.type_name), formats.NO_TYPE_HASH):
                why = f"type hash {k.type_hash} is not Jazzy's {k.type_name}"
        except formats.FormatError as e:
            why = str(e)
        if why is not None:
            skipped.add(key)
            log(f"zenstage record: skipping {key}: {why}")
            return None
        conns[key] = writer.add_connection(k.topic, k.type_name, typestore=ts)
        counts["topics"] += 1
        return conns[key]

    def on_sample(sample) -> None:
        key = str(sample.key_expr)
        payload = sample.payload.to_bytes()
        with lock:
            if state["closed"]:
                return
            conn = connection(key)
            if conn is None:
                return
            if key.endswith(f"/{clock_type.dds}/{clock_type.hash}"):
                try:
                    c = ts.deserialize_cdr(payload, messages.CLOCK).clock
                    state["sim_ns"] = c.sec * NS + c.nanosec
                except Exception:  # a malformed clock is recorded, not believed
                    pass
            writer.write(conn, state["sim_ns"], payload)
            counts["messages"] += 1

    def on_clock(sample) -> None:  # a zenstage server's own clock: the episode's end
        if payload_sim_ns(sample.payload.to_bytes(), 0)[1]:
            state["done"] = True

    subs = [
        session.declare_subscriber(f"{formats.check_domain(domain)}/**", on_sample),
        session.declare_subscriber(wire.clock_key("*"), on_clock),
    ]
    log(f"zenstage record: recording ROS 2 domain {domain} from {connect} into {out}", flush=True)
    if ready is not None:
        ready.set()
    try:
        run_until(stop, duration, lambda: state["done"])
    finally:
        for s in subs:
            s.undeclare()
        with lock:
            state["closed"] = True
            writer.close()
        session.close()
    return {**counts, "sim_time_s": state["sim_ns"] / NS}


def main_record_ros2(args: argparse.Namespace) -> int:
    out = Path(args.output)
    return run_recorder(
        out,
        lambda stop: record_ros2(
            args.connect, out, args.ros_domain, args.duration, args.zenoh_config, stop
        ),
        lambda res: f"{res['messages']} messages on {res['topics']} ROS 2 topics",
    )
