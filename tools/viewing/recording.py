"""``zenstage record`` and ``zenstage replay``: a run kept at the wire, in an MCAP file.

    zenstage record [--connect ENDPOINT] [--name PREFIX] -o run.mcap [--duration S]
    zenstage replay run.mcap [--listen ENDPOINT] [--speedup X] [--wait S]

``record`` is a passive Zenoh client (it never holds the lockstep clock): it subscribes to
every key of a server (``PREFIX/**``, or every server's) and writes each sample (robot
bundles, device data, commands and ready marks, the clock) to an MCAP file, one channel per
key, payloads unchanged (msgpack, the wire schema of ``proxies/wire.py``). Each message's
``publish_time`` is the sim time it belongs to (the payload's ``time``, else the last seen),
its ``log_time`` the wall time it arrived. It stops at ``--duration``, when the episode ends
(the clock says ``done``), or at Ctrl-C, and always closes the file properly.

``replay`` opens a Zenoh router and publishes the samples again, under the same keys, paced by
their sim time over ``--speedup`` (<= 0: as fast as possible), so ``zenstage view``, a
recorder or any passive client sees the run again. It waits up to ``--wait`` seconds for a
first subscriber before it starts, so nothing is sent into the void.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

from ...client.exitcodes import EXIT_INTERRUPTED, EXIT_USER_ERROR
from ...proxies import wire, zconfig

#: MCAP's message encoding name for the payloads (they are msgpack maps, ``proxies/wire.py``).
ENCODING = "msgpack"
#: what a recording says it holds (MCAP header profile)
PROFILE = "zenstage"
NS = 1_000_000_000
#: the attachment holding the server's ``sim/req/scene`` answer, which a replay answers again
SCENE_ATTACHMENT = "scene"


class RecordingError(ValueError):
    """A bad file or endpoint: one line for the user."""


def payload_sim_ns(payload: bytes, last: int) -> tuple[int, bool]:
    """The sim time (ns) a payload belongs to, and whether it says the episode is done."""
    try:
        msg = wire.unpack(payload)
    except Exception:  # a command or anything not a map: it belongs to the last step seen
        return last, False
    clock = msg.get("clock") if isinstance(msg.get("clock"), dict) else msg  # a bundle's clock
    t = clock.get("time")
    ns = int(round(float(t) * NS)) if isinstance(t, int | float) else last
    return ns, bool(clock.get("done", False))


def open_session(cfg, connect: str, timeout: float):
    """A Zenoh session to ``connect``, retried for ``timeout`` s (a server that is still
    starting); RecordingError (one line) after that."""
    import zenoh

    deadline = time.monotonic() + timeout
    while True:
        try:
            return zenoh.open(cfg)
        except Exception as e:
            if time.monotonic() >= deadline:
                why = str(e).split(" at /")[0].strip()
                if "Unable to connect" in why:
                    why = f"nothing answered in {timeout:g} s; is zenstage serve running there?"
                raise RecordingError(f"cannot connect to {connect} ({why})") from None
            time.sleep(0.1)


def run_until(stop: threading.Event, duration: float | None, done: Callable[[], bool]) -> None:
    """Wait until ``stop`` is set, ``duration`` s of wall time have passed or ``done()``."""
    t0 = time.monotonic()
    while not stop.wait(0.05):
        if duration is not None and time.monotonic() - t0 >= duration:
            return
        if done():
            return


def stop_on_signals() -> threading.Event:
    """An event that Ctrl-C or SIGTERM sets (a recorder then closes its file properly)."""
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    return stop


def _scene(session, prefix: str | None) -> bytes | None:
    """The server's scene (walls, goals, outlines) as it answers ``sim/req/scene``, if it does."""
    key = wire.sim_request_key(prefix or "*", wire.SIM_SCENE)
    for reply in session.get(key, payload=wire.pack({}), timeout=5.0):
        if reply.ok is not None:
            return reply.ok.payload.to_bytes()
    return None


def record(
    connect: str,
    out: Path,
    prefix: str | None = None,
    duration: float | None = None,
    zenoh_config: str | None = None,
    stop: threading.Event | None = None,
    ready: threading.Event | None = None,
    timeout: float = 10.0,
) -> dict:
    """Record every sample under ``prefix`` (all if None) into ``out``; returns counts.

    Connecting is retried for ``timeout`` s, so a recorder may start before its server."""
    from mcap.writer import CompressionType, Writer

    zconfig.check_endpoint(connect)
    cfg = zconfig.config("client", connect=[connect], file=zenoh_config)
    stop = stop or threading.Event()
    lock = threading.Lock()
    channels: dict[str, int] = {}
    counts = {"messages": 0, "channels": 0}
    state = {"sim_ns": 0, "done": False, "closed": False}
    session = open_session(cfg, connect, timeout)
    fh = open(out, "wb")  # noqa: SIM115 (closed in finally, after the subscriber)
    # unchunked: each message is on disk as it comes, so a recording cut short by a crash
    # keeps everything before the cut (read() says where it ends)
    writer = Writer(fh, compression=CompressionType.NONE, use_chunking=False)
    writer.start(profile=PROFILE, library=f"zenstage wire schema {wire.SCHEMA_VERSION}")

    def on_sample(sample) -> None:
        key = str(sample.key_expr)
        payload = sample.payload.to_bytes()
        with lock:
            if state["closed"]:  # a sample that arrives while the file closes
                return
            ns, done = payload_sim_ns(payload, state["sim_ns"])
            state["sim_ns"] = ns
            cid = channels.get(key)
            if cid is None:
                cid = writer.register_channel(key, ENCODING, schema_id=0)
                channels[key] = cid
                counts["channels"] += 1
            writer.add_message(cid, time.time_ns(), payload, ns, sequence=counts["messages"])
            counts["messages"] += 1
            if done and key.endswith("/sim/clock"):
                state["done"] = True

    sub = session.declare_subscriber(f"{prefix}/**" if prefix else "**", on_sample)
    scene = _scene(session, prefix)
    if scene is not None:  # what a viewer of the replay draws once (sim/req/scene)
        now = time.time_ns()
        with lock:
            writer.add_attachment(now, now, SCENE_ATTACHMENT, ENCODING, scene)
    if ready is not None:
        ready.set()
    try:
        run_until(stop, duration, lambda: state["done"])
    finally:
        sub.undeclare()
        with lock:
            state["closed"] = True
            writer.finish()
            fh.close()
        session.close()
    return {**counts, "sim_time_s": state["sim_ns"] / NS}


def read(path: Path, attachments: dict | None = None) -> list[tuple[str, int, bytes]]:
    """Every message of a recording as (key, sim time ns, payload), in file order; its
    attachments (name -> bytes) into ``attachments`` if given.

    Read front to back (no index needed), so a recording cut short says where it broke."""
    from mcap.records import Attachment, Channel, Footer, Message
    from mcap.stream_reader import StreamReader

    if not path.exists():
        raise RecordingError(f"{path}: no such file")
    out: list[tuple[str, int, bytes]] = []
    topics: dict[int, str] = {}
    complete = False
    try:
        with open(path, "rb") as fh:
            for rec in StreamReader(fh, validate_crcs=True).records:
                if isinstance(rec, Channel):
                    topics[rec.id] = rec.topic
                elif isinstance(rec, Message):
                    out.append((topics[rec.channel_id], rec.publish_time, rec.data))
                elif isinstance(rec, Attachment) and attachments is not None:
                    attachments[rec.name] = rec.data
                elif isinstance(rec, Footer):
                    complete = True
    except Exception as e:  # the mcap reader's errors for cut or garbled bytes vary
        why = str(e).splitlines()[0] if str(e) else type(e).__name__
        if type(e).__name__ == "EndOfFile":
            why = "the file ends in the middle of a record"
        raise RecordingError(
            f"{path}: not a complete MCAP recording ({_where(out)}: {why})"
        ) from None
    if not complete:
        raise RecordingError(
            f"{path}: not a complete MCAP recording ({_where(out)}: the file ends before "
            "its footer)"
        )
    return out


def _where(out: list) -> str:
    return f"broken after {len(out)} messages" if out else "broken before the first message"


def replay(
    path: Path,
    listen: str,
    speedup: float = 1.0,
    wait: float = 10.0,
    zenoh_config: str | None = None,
    log=print,
) -> dict:
    """Publish a recording's samples again under their keys, paced by sim time."""
    import zenoh

    extra: dict[str, bytes] = {}
    msgs = read(path, extra)
    zconfig.check_endpoint(listen, "listen")
    cfg = zconfig.config("router", listen=[listen], file=zenoh_config)
    try:
        session = zenoh.open(cfg)
    except Exception as e:
        raise RecordingError(f"cannot listen on {listen}: {str(e).split(' at /')[0]}") from None
    try:
        pubs = {}
        for key, _, _ in msgs:
            if key not in pubs:
                pubs[key] = session.declare_publisher(
                    key, congestion_control=zenoh.CongestionControl.BLOCK
                )
        scene = extra.get(SCENE_ATTACHMENT)
        if scene is not None:  # a viewer asks for the scene first, as of a live server
            prefix = wire.unpack(scene, "scene").get("prefix", "*")
            answer = session.declare_queryable(  # noqa: F841 (kept: undeclared when dropped)
                wire.sim_request_key(prefix, wire.SIM_SCENE), lambda q: q.reply(q.key_expr, scene)
            )
        log(f"zenstage replay: {path} ({len(msgs)} messages, {len(pubs)} keys) on {listen}")
        deadline = time.monotonic() + wait
        while wait > 0 and time.monotonic() < deadline:
            if any(p.matching_status.matching for p in pubs.values()):
                break
            time.sleep(0.02)
        else:
            if wait > 0:
                log(f"zenstage replay: no subscriber after {wait:g} s; replaying anyway")
        t0 = time.perf_counter()
        sim0 = msgs[0][1] if msgs else 0
        for key, ns, payload in msgs:
            if speedup > 0:
                delay = (ns - sim0) / NS / speedup - (time.perf_counter() - t0)
                if delay > 0:
                    time.sleep(delay)
            pubs[key].put(payload)
        time.sleep(0.2)  # let the last samples leave before the session closes
    finally:
        session.close()
    return {"messages": len(msgs), "keys": len(pubs), "wall_s": time.perf_counter() - t0}


def main_record(args: argparse.Namespace) -> int:
    out = Path(args.output)
    return run_recorder(
        out,
        lambda stop: record(args.connect, out, args.name, args.duration, args.zenoh_config, stop),
        lambda res: f"{res['messages']} messages on {res['channels']} keys",
    )


def run_recorder(
    out: Path, recorder: Callable[[threading.Event], dict], what: Callable[[dict], str]
) -> int:
    """A recording command: ``recorder(stop)`` until Ctrl-C or its end, then one line."""
    if not out.parent.exists():
        print(f"zenstage record: -o {out}: no such directory {out.parent}", file=sys.stderr)
        return EXIT_USER_ERROR
    try:
        res = recorder(stop_on_signals())
    except (RecordingError, zconfig.ConfigError) as e:
        print(f"zenstage record: {e}", file=sys.stderr)
        return EXIT_USER_ERROR
    print(f"zenstage record: {out}: {what(res)}, up to sim time {res['sim_time_s']:.1f} s")
    return 0


def main_replay(args: argparse.Namespace) -> int:
    try:
        res = replay(Path(args.recording), args.listen, args.speedup, args.wait, args.zenoh_config)
    except (RecordingError, zconfig.ConfigError) as e:
        print(f"zenstage replay: {e}", file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        print("zenstage replay: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    print(f"zenstage replay: {res['messages']} messages in {res['wall_s']:.1f} s")
    return 0
