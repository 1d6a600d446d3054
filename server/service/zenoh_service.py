"""The Zenoh device server: a World's devices on Zenoh keys, in lockstep or free-running.

Lockstep (``sync``): the server publishes step k (every device's data, then the clock), waits
until every registered lockstep client has said it is done with k (``<p>/sim/ready``, carrying
that client's commands) or has lost its liveliness token, then steps. With no lockstep client
the clock stands still. Free-running: the world steps every ``interval_sim / speedup`` seconds
(``speedup <= 0``: as fast as possible) whatever the clients do.

Every input is untrusted: a malformed or oversized payload, an unknown key or a command for a
device that does not exist is dropped, counted and logged once per source; the server never
dies of input. The simulation is only touched under ``self.lock``.
"""

from __future__ import annotations

import contextlib
import sys
import threading
import time
from collections import Counter

import zenoh

from ...proxies import wire, zconfig
from ..sim.world import World
from .devices import DeviceServer
from .lockstep import Lockstep
from .options import ServeOptions, ServiceError, server_settings

__all__ = ["ServeOptions", "Service", "ServiceError", "server_settings"]

#: Lockstep must not lose a step's data: publishers block rather than drop when queues fill.
BLOCK = zenoh.CongestionControl.BLOCK
#: Chosen: how long a lockstep wait sleeps between checks for stop requests (s).
WAIT_SLICE = 0.05
#: Chosen: after ``quit_time`` the server lingers this long so clients read the final state.
LINGER_S = 0.5
#: Chosen: how long a client that asked for a lockstep snapshot has to show its liveliness token
#: (it declares the token first, so it is normally there already) before the clock stops
#: waiting for it (s).
JOIN_GRACE = 1.0
#: Chosen: input sources whose drops are counted (and logged) one by one; beyond this many,
#: further sources share one counter, so hostile input cannot grow the server's memory.
MAX_SOURCES = 1000
OTHER_SOURCES = "(other sources)"


def _log_stderr(line: str) -> None:
    """One write per line: Zenoh threads log concurrently and must not interleave."""
    sys.stderr.write(line + "\n")
    sys.stderr.flush()


class Service:
    """Serve ``world`` on Zenoh until :meth:`stop` (or ``quit_time`` unless ``stay``)."""

    def __init__(self, world: World, opts: ServeOptions, log=None) -> None:
        self.world = world
        self.opts = opts
        self.prefix = opts.name or world.name
        self.log = log or _log_stderr
        try:
            self.dev = DeviceServer(world, self.prefix)
        except ValueError as e:
            raise ServiceError(str(e)) from None
        self.lockstep = Lockstep(self.dev)
        self.lock = threading.RLock()
        self.cond = threading.Condition(self.lock)
        #: The lockstep clients the clock waits for: those whose liveliness token is up, and
        #: those that asked for a lockstep snapshot and have JOIN_GRACE to show theirs.
        self.sync_clients: set[str] = set()
        self.joining: dict[str, float] = {}  # client -> deadline (time.monotonic())
        self.dropped: Counter[str] = Counter()
        self._logged: set[str] = set()
        self._stop = threading.Event()
        self.settings = server_settings(opts)
        self.endpoints = ", ".join(self.settings["listen"]["endpoints"])
        try:
            cfg = zconfig.build(self.settings, opts.zenoh_config)
        except zconfig.ConfigError as e:
            raise ServiceError(str(e)) from None
        try:
            self.session = zenoh.open(cfg)
        except Exception as e:
            msg = str(e).split(" at /")[0]
            if "Address already in use" in msg:
                msg = f"{self.endpoints} is already in use (another zenstage serve?)"
            raise ServiceError(f"cannot listen on {self.endpoints}: {msg}") from None
        s = self.session
        self.publishers = {}
        #: key -> is anyone subscribed? Kept by Zenoh matching listeners, so that a step costs
        #: no put for keys nobody listens to (most clients take only their robot's bundle).
        self.matching: dict[str, bool] = {}
        self._listeners = []
        #: (robot, its bundle key, its devices' data keys), built once for every step's publish
        self._robot_keys = [
            (robot, wire.bundle_key(self.prefix, robot), [self.dev.key(d) for d in devs])
            for robot, devs in self.dev.by_robot.items()
        ]
        #: robot -> does anyone listen to one of its device keys? Kept with ``matching``.
        self.device_heard: dict[str, bool] = {}
        self._clock_key = wire.clock_key(self.prefix)
        # (key, the robot whose device it is or None, that robot's device keys)
        keys: list[tuple[str, str | None, list[str]]] = [(self._clock_key, None, [])]
        for robot, bkey, dkeys in self._robot_keys:
            keys += [(k, robot, dkeys) for k in dkeys] + [(bkey, None, [])]
        for k, robot, dkeys in keys:
            # REMOTE: the server's own subscriber on <p>/** does not count as a listener
            pub = s.declare_publisher(
                k, congestion_control=BLOCK, allowed_destination=zenoh.Locality.REMOTE
            )
            self.publishers[k] = pub
            self.matching[k] = pub.matching_status.matching
            self._listeners.append(pub.declare_matching_listener(self._matcher(k, robot, dkeys)))
        for robot, _, dkeys in self._robot_keys:
            self.device_heard[robot] = any(self.matching[k] for k in dkeys)
        self.clock_pub = self.publishers[self._clock_key]
        p = self.prefix
        self._subs = [
            # one subscriber for everything clients put: one Python callback per message
            s.declare_subscriber(f"{p}/**", self._on_put, allowed_origin=zenoh.Locality.REMOTE),
            s.liveliness().declare_subscriber(f"{p}/alive/sync/*", self._on_token, history=True),
        ]
        self._queryables = [
            s.declare_queryable(f"{p}/*/*/*/req/*", self._on_device_request),
            s.declare_queryable(f"{p}/sim/req/*", self._on_sim_request),
        ]
        self.token = s.liveliness().declare_token(wire.server_token(p))
        self.ros = None
        if opts.ros2 is not None:  # ROS 2 topics on this session (only with --ros2)
            from .ros2.node import open_node

            try:
                self.ros = open_node(s, self.dev, self.lock, self._drop, opts.ros2)
            except ValueError as e:
                self.close()
                raise ServiceError(str(e)) from None

    def _matcher(self, key: str, robot: str | None, dkeys: list[str]):
        """``key``'s matching listener (a key of ``robot``'s ``dkeys``, or robot None)."""

        def on_status(status: zenoh.MatchingStatus) -> None:
            self.matching[key] = status.matching
            if robot is not None:
                self.device_heard[robot] = any(self.matching.get(k, False) for k in dkeys)

        return on_status

    # -- input handlers (Zenoh threads) ---------------------------------------------------
    def _drop(self, source: str, reason: str) -> None:
        with self.lock:
            if source not in self.dropped and len(self.dropped) >= MAX_SOURCES:
                source = OTHER_SOURCES
            self.dropped[source] += 1
            first = source not in self._logged
            self._logged.add(source)
        if first:
            self.log(
                f"zenstage serve: dropped input from {source}: {reason} (further drops counted)"
            )

    def _on_command(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        try:
            payload = sample.payload.to_bytes()
            with self.lock:
                self.dev.command(key, payload)
        except wire.WireError as e:
            self._drop(key, str(e))
        except Exception as e:  # never die of input
            self._drop(key, f"{type(e).__name__}: {e}")

    def _on_ready(self, sample: zenoh.Sample, key: str, robot: str) -> None:
        source = key
        try:
            msg = wire.unpack(sample.payload.to_bytes(), "ready")
            client = msg.get("client")
            tick = msg.get("tick")
            cmds = msg.get("cmds", [])
            if (
                not isinstance(client, str)
                or not isinstance(tick, int)
                or not isinstance(cmds, list)
            ):
                raise wire.WireError("ready: expected client (str), tick (int), cmds (list)")
            source = f"{source} ({client})"
            with self.cond:
                if client not in self.sync_clients:  # not an impostor's clock, nor its commands
                    raise wire.WireError(f"ready: {client!r} is not a lockstep client")
                # a bad command, or one for another robot, is dropped; the others still apply
                self.lockstep.apply(
                    cmds, lambda k, why: self._drop(f"{k} ({client})", why), robot=robot
                )
                self.lockstep.mark(client, tick)
                self._step_if_ready()
        except wire.WireError as e:
            self._drop(source, str(e))
        except Exception as e:
            self._drop(source, f"{type(e).__name__}: {e}")

    def _on_put(self, sample: zenoh.Sample) -> None:
        """Dispatch what a client put: a ready mark, a command, or an unknown key (dropped)."""
        key = str(sample.key_expr)
        k = wire.parse_key(key)
        if k.kind == wire.K_READY:
            self._on_ready(sample, key, k.robot)
            return
        if k.kind == wire.K_DEVICE and k.leaf == "cmd":
            self._on_command(sample)
            return
        published = k.kind in (wire.K_CLOCK, wire.K_BUNDLE) or k.leaf == "data"
        self._drop(key, "clients do not publish data" if published else "unknown key")

    def _on_token(self, sample: zenoh.Sample) -> None:
        client = wire.parse_key(str(sample.key_expr)).name
        with self.cond:
            self.joining.pop(client, None)
            if sample.kind == zenoh.SampleKind.DELETE:
                self.sync_clients.discard(client)
                self.lockstep.forget(client)
            else:
                self._join(client)
            self._step_if_ready()

    def _join(self, client: str) -> None:
        """A lockstep client arrives (lock held). The first one after a quiet spell gets a fresh
        episode from the world's seed: a controller started on a served world begins at
        step 0, not where the last one left it (or after its quit_time)."""
        if client in self.sync_clients:
            return
        first = not self.sync_clients
        self.sync_clients.add(client)
        w = self.world
        if first and self.opts.sync and (w.done or w.step_count > 0):
            self.dev.reset(w.seed)
            self._publish()
            self.cond.notify_all()

    def _expire_joiners(self) -> bool:
        """Stop waiting for snapshot-registered clients that never showed a token (lock held)."""
        now = time.monotonic()
        late = [c for c, deadline in self.joining.items() if deadline < now]
        for c in late:
            del self.joining[c]
            self.sync_clients.discard(c)
            self.lockstep.forget(c)
            self._drop(
                f"{wire.sim_request_key(self.prefix, wire.SIM_SNAPSHOT)} ({c})",
                f"lockstep client {c!r} never showed its liveliness token",
            )
        return bool(late)

    def _reply(self, query: zenoh.Query, fn) -> None:
        key = str(query.key_expr)
        try:
            payload = query.payload.to_bytes() if query.payload is not None else None
            with self.lock:
                out = fn(key, payload)
            query.reply(query.key_expr, out)
        except wire.WireError as e:
            self._drop(key, str(e))
            query.reply_err(wire.pack({"error": str(e)}))
        except Exception as e:
            self._drop(key, f"{type(e).__name__}: {e}")
            query.reply_err(wire.pack({"error": f"internal error: {type(e).__name__}: {e}"}))

    def _on_device_request(self, query: zenoh.Query) -> None:
        self._reply(query, self.dev.request)

    def _on_sim_request(self, query: zenoh.Query) -> None:
        def handle(key: str, payload: bytes | None) -> bytes:
            req = wire.parse_key(key).name
            if req == wire.SIM_SNAPSHOT:
                self.dev.sim_request(req, payload)  # checks the request first
                msg = wire.unpack(payload, "snapshot")
                client = msg.get("client")
                fresh = isinstance(client, str) and client and client not in self.sync_clients
                if msg.get("sync") is True and fresh:  # registered before it sees this step
                    self.joining[client] = time.monotonic() + JOIN_GRACE
                    self._join(client)
                return self.dev.sim_request(req, payload)  # after any fresh episode
            if req == wire.SIM_STATS:
                return wire.pack(
                    {
                        "dropped": dict(self.dropped),
                        "tick": self.dev.tick,
                        "sync_clients": {
                            c: self.lockstep.marks.get(c, -1) for c in self.sync_clients
                        },
                    }
                )
            out = self.dev.sim_request(req, payload)
            if req == wire.SIM_RESET:
                self._publish()
                self.cond.notify_all()
            return out

        self._reply(query, handle)

    # -- the loop ---------------------------------------------------------------------------
    def _publish(self) -> None:
        """Publish every device's data and the clock (caller holds the lock)."""
        listening = self.matching
        heard = self.device_heard
        for robot, bkey, _ in self._robot_keys:
            per_device = heard[robot]
            if not (listening[bkey] or per_device):
                continue
            msgs, bundle = self.dev.robot_data(robot, per_device)
            for key, payload in msgs:
                if listening[key]:
                    self.publishers[key].put(payload)
            if listening[bkey]:
                self.publishers[bkey].put(bundle)
        if listening[self._clock_key]:
            self.clock_pub.put(self.dev.clock())
        if self.ros is not None:
            self.ros.publish()

    def stop(self) -> None:
        self._stop.set()
        with self.cond:
            self.cond.notify_all()

    def _step_if_ready(self) -> None:
        """Lockstep: step as soon as the last client is ready, in the thread that saw it.

        Stepping here rather than waking the main loop saves a thread hand-off per step.
        The caller holds the lock.
        """
        if self.opts.sync and not self._stop.is_set() and not self.world.done and self._all_ready():
            self._advance()
        if self.world.done:
            self.cond.notify_all()  # the main loop handles the episode's end (quit_time)

    def _all_ready(self) -> bool:
        return self.lockstep.all_ready(self.sync_clients)

    def _advance(self) -> None:
        self.lockstep.advance()
        self._publish()

    def run(self) -> int:
        """Serve until stopped (or ``quit_time``, unless ``stay``); returns the exit code."""
        w = self.world
        with self.lock:
            self._publish()
        period = w.interval_sim / self.opts.speedup if self.opts.speedup > 0 else 0.0
        next_t = time.perf_counter()
        try:
            while not self._stop.is_set():
                with self.cond:
                    if w.done:
                        timeout = w.episode.status == "timeout"
                        if timeout and not self.opts.stay and not self.opts.sync:
                            self.log(f"zenstage serve: quit_time {w.quit_time:g} s reached")
                            break  # Stage quits at quit_time; lockstep waits for the next client
                        self.cond.wait(WAIT_SLICE)  # until a reset starts a new episode
                        continue
                    if self.opts.sync:  # steps happen in _step_if_ready
                        if self.joining and self._expire_joiners():
                            self._step_if_ready()
                        self.cond.wait(WAIT_SLICE)
                        continue
                    self._advance()
                if period > 0:
                    next_t += period
                    delay = next_t - time.perf_counter()
                    if delay > 0:
                        self._stop.wait(delay)
                    else:
                        next_t = time.perf_counter()
            else:
                return 0
            time.sleep(LINGER_S)
        finally:
            self.close()
        return 0

    def close(self) -> None:
        if self.ros is not None:
            self.ros.close()
        with contextlib.suppress(Exception):
            self.token.undeclare()
        with contextlib.suppress(Exception):
            self.session.close()
