"""The options of the viewing commands: record and replay (``recording.py``) and view
(``view.py``), each added by ``add_X(command)`` (``cli.py`` lists them). A command's code is
imported only when it runs: view needs Rerun, an optional extra.
"""

from __future__ import annotations

import argparse
import sys

from ...client.options import finite_float, port, positive_seconds, seconds, writable_output
from ...proxies import wire
from ..common import EXIT_USER_ERROR, Command


def cmd_record(args: argparse.Namespace) -> int:
    if args.ros2:
        from ..commands import ros_domain

        args.ros_domain = ros_domain(args.ros_domain_id)
        if args.ros_domain is None:
            return EXIT_USER_ERROR
        from . import rosbag

        return rosbag.main_record_ros2(args)
    try:
        writable_output(".mcap")(args.output)
    except argparse.ArgumentTypeError as e:
        print(f"zenstage record: -o/--output {e}", file=sys.stderr)
        return EXIT_USER_ERROR
    from . import recording

    return recording.main_record(args)


def cmd_replay(args: argparse.Namespace) -> int:
    from . import recording

    return recording.main_replay(args)


def cmd_view(args: argparse.Namespace) -> int:
    try:
        from . import view
    except ImportError:
        print("zenstage view: needs Rerun: pip install 'zenstage[view]'", file=sys.stderr)
        return EXIT_USER_ERROR
    return view.main(args)


def add_record(command: Command) -> None:
    rec = command("record", "record every sample of a server (bundles, data, commands) to MCAP")
    rec.add_argument("--connect", default=wire.endpoint(), help="the server's Zenoh endpoint")
    rec.add_argument("--name", help="only this server's keys (its prefix; none given: all)")
    rec.add_argument(
        "-o",
        "--output",
        required=True,
        help="the MCAP to write (with --ros2: the rosbag2 folder to make, MCAP inside)",
    )
    rec.add_argument(
        "--ros2",
        action="store_true",
        help="record the ROS 2 topics of a domain (serve --ros2, and any ROS 2 node's) as a "
        "rosbag2 folder in MCAP, with ROS 2 schemas",
    )
    rec.add_argument(
        "--ros-domain-id",
        help="with --ros2: the domain (0-232; none given: $ROS_DOMAIN_ID, else 0)",
    )
    rec.add_argument(
        "--duration",
        type=positive_seconds,
        help="stop after this many s of wall time (none given: at the episode's end or Ctrl-C)",
    )
    rec.add_argument("--zenoh-config", help="a Zenoh JSON5 config file (credentials, TLS)")
    rec.set_defaults(func=cmd_record)


def add_view(command: Command) -> None:
    vw = command("view", "watch a world live in Rerun (a passive client), or save a recording")
    vw.add_argument("--connect", default=wire.endpoint(), help="the server's Zenoh endpoint")
    vw.add_argument("--name", help="the server's prefix (none given: the first that answers)")
    vw.add_argument("--robot", action="append", help="only this robot (repeatable)")
    vw.add_argument("--web", action="store_true", help="serve Rerun's web viewer on 127.0.0.1")
    vw.add_argument("--web-port", type=port, default=9090, help="the web viewer's port")
    vw.add_argument(
        "--grpc-port", type=port, default=9876, help="the port the web viewer reads the data from"
    )
    vw.add_argument(
        "--save",
        type=writable_output(".rrd"),
        help="write a Rerun recording (.rrd) instead of showing it",
    )
    vw.add_argument(
        "--duration",
        type=positive_seconds,
        help="stop after this many s of wall time, the web viewer too (none given: Ctrl-C)",
    )
    vw.add_argument(
        "--timeout", type=positive_seconds, default=10.0, help="wait this long for the server"
    )
    vw.add_argument("--zenoh-config", help="a Zenoh JSON5 config file (credentials, TLS)")
    vw.set_defaults(func=cmd_view)


def add_replay(command: Command) -> None:
    rep = command("replay", "publish a recording again under its keys, for passive clients")
    rep.add_argument("recording", help="an MCAP file from zenstage record")
    rep.add_argument("--listen", default=wire.endpoint(), help="Zenoh endpoint to listen on")
    rep.add_argument(
        "--speedup",
        type=finite_float,
        default=1.0,
        help="multiple of the recorded sim time (<= 0: max)",
    )
    rep.add_argument(
        "--wait", type=seconds, default=10.0, help="wait this long (s) for a first subscriber"
    )
    rep.add_argument("--zenoh-config", help="a Zenoh JSON5 config file (routers, TLS, ACL)")
    rep.set_defaults(func=cmd_replay)
