"""``zenstage view``: watch a running (or replayed) world in Rerun, on a sim-time timeline.

    zenstage view [--connect ENDPOINT] [--name PREFIX] [--robot NAME ...] [--web] [--save F.rrd]

A passive Zenoh client (it never holds the lockstep clock). Once per layout it asks the server
for the scene (``sim/req/scene``: walls and floorplans, goal zones, outlines, where each ranger
reading's ray starts) and logs it (y negated: Rerun's 2-D views point y down); every
step it logs each robot's outline and pose, its trail,
its ranger rays and hits, blobfinder blobs, camera images, collisions as events and the episode
clock, all from the robots' bundles (``proxies/wire.py``). ``--web`` serves Rerun's web viewer
on 127.0.0.1 and prints the address; ``--save`` writes a recording; with neither, the native
viewer is spawned (where a display exists).

:class:`RerunLog` does the logging and knows nothing of Zenoh, so a test can feed it a world
in-process and read the recording back.
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import sys
import threading
import time
from pathlib import Path

import numpy as np

from ...client.exitcodes import EXIT_USER_ERROR
from ...proxies import wire, zconfig

#: Rerun's timeline of the simulation clock
TIMELINE = "sim_time"
#: Chosen: a trail is logged again every this many steps (a whole strip each time)
TRAIL_EVERY = 5


class ViewError(ValueError):
    """A bad option or an unreachable server: one line for the user."""


def _strips(edges) -> list[list[list[float]]]:
    """Segments (x0 y0 x1 y1) as two-point strips, y negated (see :func:`_up`)."""
    return [[[e[0], -e[1]], [e[2], -e[3]]] for e in edges]


def _up(pts) -> np.ndarray:
    """World points as Rerun draws them: its 2-D views point y down, so y is negated and the
    picture is the one ``zenstage render`` draws (y up)."""
    return np.asarray(pts, dtype=float).reshape(-1, 2) * [1.0, -1.0]


def _place(pose, pts: np.ndarray) -> np.ndarray:
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return np.column_stack(
        [pose[0] + c * pts[:, 0] - s * pts[:, 1], pose[1] + s * pts[:, 0] + c * pts[:, 1]]
    )


class RerunLog:
    """A world's scene and steps, logged to one Rerun recording stream."""

    def __init__(self, rec, robots: list[str] | None = None) -> None:
        self.rec = rec
        self.only = set(robots) if robots else None
        self.scene: dict | None = None
        self.trails: dict[str, list[list[float]]] = {}
        self.collisions: dict[str, int] = {}
        self.status: str | None = None
        self.steps = 0

    def log_scene(self, sc: dict) -> None:
        import rerun as rr

        self.scene = sc
        self.trails = {}
        rec = self.rec
        rec.log(
            "world/walls",
            rr.LineStrips2D(_strips(sc["walls"]), colors=np.asarray(sc["wall_colors"])),
            static=True,
        )
        polys = [np.asarray(p) for ps in sc["goals"] for p in ps]
        goals = [_up(np.vstack([p, p[:1]])) for p in polys]
        rec.log("world/goals", rr.LineStrips2D(goals, colors=[0, 200, 0]), static=True)
        x0, y0, x1, y1 = sc["bounds"]
        rec.log(
            "world/info",
            rr.TextDocument(
                f"world {sc['world']}: {x1 - x0:.2f} x {y1 - y0:.2f} m, "
                f"robots {', '.join(sc['robots'])}"
            ),
            static=True,
        )

    def log_step(self, robot: str, bundle: dict) -> None:
        """One robot's step from its bundle (``wire.unpack`` of ``PREFIX/ROBOT/bundle``)."""
        import rerun as rr

        if self.scene is None or (self.only and robot not in self.only):
            return
        rec = self.rec
        clock = bundle["clock"]
        rec.set_time(TIMELINE, duration=float(clock["time"]))
        info = self.scene["robots"].get(robot)
        if info is None:
            return
        base = f"world/robots/{robot}"
        pose = None
        for iface, index, body in bundle["devices"]:
            if iface == "position2d" and index == 0:
                pose = body["pos"]
        if pose is None:
            return
        color = (np.asarray(info["color"]) * 255).astype(np.uint8)
        outline = np.asarray(info["outline"], dtype=float).reshape(-1, 4)
        body = np.hstack([_place(pose, outline[:, :2]), _place(pose, outline[:, 2:])])
        rec.log(f"{base}/body", rr.LineStrips2D(_strips(body), colors=color))
        rec.log(f"{base}/pose", rr.Points2D(_up(pose[:2]), colors=color, radii=0.02))
        trail = self.trails.setdefault(robot, [])
        trail.append([float(pose[0]), float(pose[1])])
        if len(trail) % TRAIL_EVERY == 1:
            rec.log(f"{base}/trail", rr.LineStrips2D([_up(trail)], colors=color, radii=0.01))
        for iface, index, body in bundle["devices"]:
            if iface == "ranger":
                self._rays(f"{base}/ranger{index}", pose, info["rangers"].get(str(index)), body)
            elif iface == "blobfinder":
                self._blobs(f"cameras/{robot}/blobfinder{index}", body)
            elif iface == "camera":
                img = np.frombuffer(body["image"], dtype=np.uint8)
                rec.log(
                    f"cameras/{robot}/camera{index}",
                    rr.Image(img.reshape(body["height"], body["width"], 3)),
                )
        hits = int(clock.get("episode", {}).get("collisions", {}).get(robot, 0))
        if hits > self.collisions.get(robot, 0):
            rec.log("events", rr.TextLog(f"{robot}: collision {hits}", level="WARN"))
        self.collisions[robot] = hits
        status = clock.get("episode", {}).get("status")
        if status != self.status:
            rec.log("events", rr.TextLog(f"episode: {status}", level="INFO"))
            self.status = status
        rec.log("episode/time", rr.Scalars(float(clock["time"])))
        self.steps += 1

    def _rays(self, path: str, pose, rays, body: dict) -> None:
        import rerun as rr

        if not rays:
            return
        ranges = wire.from_f32(body["ranges"], "ranges")
        r = np.asarray(rays, dtype=float)
        if len(r) != len(ranges):  # an IR ranger reports raw values: draw its full rays only
            return
        start = _place(pose, r[:, :2])
        head = pose[2] + r[:, 2]
        end = start + np.column_stack([np.cos(head), np.sin(head)]) * ranges[:, None]
        strips = np.stack([_up(start), _up(end)], axis=1)
        self.rec.log(path, rr.LineStrips2D(strips, radii=0.003))
        hit = ranges < r[:, 3] - 1e-6
        self.rec.log(f"{path}/hits", rr.Points2D(_up(end[hit]), radii=0.015, colors=[255, 60, 0]))

    def _blobs(self, path: str, body: dict) -> None:
        import rerun as rr

        fields = wire.BLOB_FIELDS
        boxes = [dict(zip(fields, b, strict=True)) for b in body["blobs"]]
        self.rec.log(
            path,
            rr.Boxes2D(
                mins=[[b["left"], b["top"]] for b in boxes] or np.zeros((0, 2)),
                sizes=[[b["right"] - b["left"], b["bottom"] - b["top"]] for b in boxes]
                or np.zeros((0, 2)),
            ),
        )


def _scene(session, prefix: str | None, timeout: float) -> tuple[str, dict]:
    key = wire.sim_request_key(prefix or "*", wire.SIM_SCENE)
    deadline = time.monotonic() + timeout
    while True:
        for reply in session.get(key, payload=wire.pack({}), timeout=2.0):
            if reply.ok is not None:
                sc = wire.unpack(reply.ok.payload.to_bytes(), "scene")
                return str(sc["prefix"]), sc
        if time.monotonic() >= deadline:
            raise ViewError(
                f"no zenstage server answered {key} in {timeout:g} s "
                "(is zenstage serve, or zenstage replay, running there?)"
            )
        time.sleep(0.2)


def _open(connect: str, timeout: float, zenoh_config: str | None):
    import zenoh

    zconfig.check_endpoint(connect)
    cfg = zconfig.config("client", connect=[connect], file=zenoh_config)
    deadline = time.monotonic() + timeout
    while True:
        try:
            return zenoh.open(cfg)
        except Exception:
            if time.monotonic() >= deadline:
                why = "is zenstage serve running?"
                raise ViewError(f"cannot connect to {connect} ({why})") from None
            time.sleep(0.1)


def discover(
    connect: str,
    timeout: float = 10.0,
    zenoh_config: str | None = None,
    prefix: str | None = None,
    robots: list[str] | None = None,
) -> str:
    """The prefix of the server ``prefix`` (None: the first, or a replay) that answers at
    ``connect``; each of ``robots`` must be one of its robots, else a ViewError naming them."""
    session = _open(connect, timeout, zenoh_config)
    try:
        prefix, sc = _scene(session, prefix, timeout)
    finally:
        session.close()
    unknown = [r for r in robots or () if r not in sc["robots"]]
    if unknown:
        known = ", ".join(sc["robots"]) or "none"
        raise ViewError(f"--robot {unknown[0]}: no such robot in {prefix} (known: {known})")
    return prefix


def watch(
    connect: str,
    log: RerunLog,
    prefix: str | None = None,
    stop: threading.Event | None = None,
    timeout: float = 10.0,
    zenoh_config: str | None = None,
    duration: float | None = None,
    on_ready=lambda prefix: None,
) -> int:
    """Log a server's world until ``stop`` (or ``duration`` s); returns the steps logged.
    ``on_ready(prefix)`` is called once the scene is logged and the bundles are subscribed."""
    stop = stop or threading.Event()
    session = _open(connect, timeout, zenoh_config)
    lock = threading.Lock()
    try:
        prefix, sc = _scene(session, prefix, timeout)
        log.log_scene(sc)
        last_step = {"n": -1}

        def on_bundle(sample) -> None:
            robot = wire.parse_key(str(sample.key_expr)).robot
            b = wire.unpack(sample.payload.to_bytes(), "bundle")
            with lock:
                step = int(b["clock"].get("step", 0))
                if step < last_step["n"]:  # a reset: a new layout (S3 re-places its blocks)
                    _, fresh = _scene(session, prefix, timeout)
                    log.log_scene(fresh)
                last_step["n"] = step
                log.log_step(robot, b)

        sub = session.declare_subscriber(f"{prefix}/*/bundle", on_bundle)
        on_ready(prefix)
        t0 = time.monotonic()
        while not stop.wait(0.1):
            if duration is not None and time.monotonic() - t0 >= duration:
                break
        sub.undeclare()
    finally:
        session.close()
    return log.steps


def record_world_and_mind(endpoint: str, path: str, robot: str, then):
    """A view of the world at ``endpoint`` and a trace that logs the controller's mind (and
    calls ``then``), both into the Rerun recording ``path``; returns (trace, stop). For
    ``zenstage demo --record`` and ``zenstage experiment --record``."""
    from ...client.stl.mindview import MindLog, open_stream

    prefix = discover(endpoint)
    rec = open_stream(prefix, None, path)
    mind = MindLog(rec, robot)
    stop, ready = threading.Event(), threading.Event()
    t = threading.Thread(
        target=watch,
        args=(endpoint, RerunLog(rec), prefix, stop),
        kwargs={"on_ready": lambda _p: ready.set()},
        daemon=True,
    )
    t.start()
    ready.wait(10)

    def trace(c) -> None:
        then(c)
        mind(c)

    def finish() -> None:
        time.sleep(0.2)  # the last bundles
        stop.set()
        t.join(10)
        rec.flush()

    return trace, finish


def serve_web(rec, web_port: int, grpc_port: int) -> str:
    """Rerun's web viewer and its gRPC server on 127.0.0.1 only (the SDK's own servers bind
    every interface), as a ``rerun`` subprocess that ends with this one; ``rec`` streams to it.
    Returns the address to open."""
    import atexit
    import subprocess

    for port in (web_port, grpc_port):
        if _in_use(port):
            raise ViewError(f"127.0.0.1:{port} is in use (give --web-port / --grpc-port)")
    proc = subprocess.Popen(
        [sys.executable, "-m", "rerun", "--serve-web", "--bind", "127.0.0.1", "--port",
         str(grpc_port), "--web-viewer-port", str(web_port), "--hide-welcome-screen"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        env={**os.environ, "RERUN_ANALYTICS": "false"}, start_new_session=True,
    )  # fmt: skip
    # ``python -m rerun`` runs the viewer binary as its child: stop the whole group
    atexit.register(lambda: _killpg(proc))
    deadline = time.monotonic() + 20
    while not (_in_use(grpc_port) and _in_use(web_port)):
        if proc.poll() is not None or time.monotonic() > deadline:
            raise ViewError("Rerun's web viewer did not start (is rerun-sdk installed?)")
        time.sleep(0.1)
    grpc = f"rerun+http://127.0.0.1:{grpc_port}/proxy"
    rec.connect_grpc(grpc)
    return f"http://127.0.0.1:{web_port}/?url={grpc}"


def _killpg(proc) -> None:
    import contextlib

    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(proc.pid, signal.SIGTERM)


def _in_use(port: int) -> bool:
    import socket

    with socket.socket() as s:
        return s.connect_ex(("127.0.0.1", port)) == 0


def main(args: argparse.Namespace) -> int:
    import rerun as rr

    from ...client.stl.mindview import recording_id

    try:
        prefix = discover(args.connect, args.timeout, args.zenoh_config, args.name, args.robot)
    except (ViewError, zconfig.ConfigError) as e:
        print(f"zenstage view: {e}", file=sys.stderr)
        return EXIT_USER_ERROR
    # the world and the controller's mind (zenstage run stl --view) share one recording
    rec = rr.RecordingStream("zenstage", recording_id=recording_id(prefix))
    if args.save:
        out = Path(args.save)
        if not out.parent.exists():
            print(f"zenstage view: --save {out}: no such directory {out.parent}", file=sys.stderr)
            return EXIT_USER_ERROR
        rec.save(str(out))
    elif args.web:
        try:
            url = serve_web(rec, args.web_port, args.grpc_port)
        except ViewError as e:
            print(f"zenstage view: {e}", file=sys.stderr)
            return EXIT_USER_ERROR
        print(f"zenstage view: open {url} (Rerun's web viewer)", flush=True)
    elif os.environ.get("DISPLAY") or sys.platform == "darwin":
        rec.spawn()
    else:
        print(
            "zenstage view: no display here; give --web (a browser) or --save FILE.rrd",
            file=sys.stderr,
        )
        return EXIT_USER_ERROR
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:
        n = watch(
            args.connect, RerunLog(rec, args.robot), prefix, stop, args.timeout,
            args.zenoh_config, args.duration,
            lambda p: print(f"zenstage view: watching {p} on {args.connect}", flush=True),
        )  # fmt: skip
    except (ViewError, zconfig.ConfigError) as e:
        print(f"zenstage view: {e}", file=sys.stderr)
        return EXIT_USER_ERROR
    rec.flush()
    print(f"zenstage view: {n} robot steps logged", flush=True)
    return 0  # --duration ended (the web viewer with it) or Ctrl-C
