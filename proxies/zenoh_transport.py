"""The Zenoh transport of PlayerClient: a client-mode session to a zenstage server."""

from __future__ import annotations

import atexit
import contextlib
import re
import socket
import threading
import time
import weakref

import zenoh

from . import wire, zconfig
from .transport import PlayerError


def _settings(endpoint: str, file: str | None) -> dict:
    try:
        return zconfig.settings("client", connect=[endpoint], file=file)
    except zconfig.ConfigError as e:
        raise PlayerError("PlayerClient", str(e)) from None


def _listening(endpoint: str) -> bool:
    """Whether something accepts TCP connections at the endpoint's host and port."""
    m = re.fullmatch(r"(?:tcp|tls|ws)/\[?([^\]]+?)\]?:([0-9]+)(?:#.*)?", endpoint)
    if m is None:
        return False
    try:
        with socket.create_connection((m.group(1), int(m.group(2))), timeout=0.5):
            return True
    except OSError:
        return False


#: The error reply Zenoh itself gives a query nobody answered in time.
ZENOH_TIMEOUT = "Timeout"
#: Chosen: bundles kept unread at most (the oldest go first; a lockstep step sends one).
BUNDLE_QUEUE = 16
#: Chosen: how often (s) the waker looks for a :meth:`ZenohTransport.pump` waiting past its
#: time (a Read's timeouts and liveness checks are tenths of seconds and up).
WAKE_SLICE = 0.05
#: Chosen: a lockstep ready mark unanswered this long (s) makes the client ask the server
#: whether it arrived; one not there is sent again, and still not there this much later, the
#: server's access control is refusing our puts (it drops them silently): about 1 s in all.
#: The server handles our puts in the order they come, so its answer follows our mark.
HEARD_CHECK_S = 0.5
HEARD_RECHECK_S = 0.3

#: Transports with an open session. zenoh-python serves callbacks from non-daemon threads that
#: end only when their session closes, so an unclosed client would hang the interpreter's exit
#: (eclipse-zenoh/zenoh-python#434); these are closed before Python joins its threads.
_OPEN: weakref.WeakSet[ZenohTransport] = weakref.WeakSet()


def _close_all() -> None:
    for t in list(_OPEN):
        t.close()


def before_threads_join(fn) -> None:
    """Have ``fn`` run at exit before Python joins its non-daemon threads (atexit runs after,
    too late for zenoh's). threading's own hook for that, ``threading._register_atexit`` (what
    concurrent.futures uses), is private, so it is kept here alone, and
    ``tests/test_private_apis.py`` fails if a Python drops it; atexit then."""
    try:
        register = threading._register_atexit
    except AttributeError:  # pragma: no cover - another Python
        register = atexit.register
    register(fn)


before_threads_join(_close_all)


class ZenohTransport:
    """Finds the server at ``endpoint`` (retrying for ``timeout`` s) and talks to it."""

    queues = True  # the robot's bundles wait in a ring until pump() delivers them
    passive = True  # set_sync(robot, False) makes a passive client

    def __init__(
        self, endpoint: str, timeout: float, name: str | None = None, config: str | None = None
    ) -> None:
        self.endpoint = endpoint
        self.timeout = timeout
        self.name = name
        self.config_file = config
        self.prefix = name or ""
        self.session: zenoh.Session | None = None
        self._alive = threading.Event()
        self._entities: list = []
        self._token = None
        self._bundles = None  # the robot's bundles, queued for pump()
        self._bundle_key = ""
        self._wake_at = 0.0  # a waiting pump's deadline (time.monotonic()), 0: none waits
        #: the last ready mark while no bundle has come since: (tick, payload, when to ask
        #: the server whether it arrived, sent twice)
        self._unanswered: tuple[int, bytes, float, bool] | None = None
        self._closed = threading.Event()

    def _user(self) -> str | None:
        """The user/password login's user, if our config has one."""
        return (self.settings.get("transport", {}).get("auth", {}).get("usrpwd") or {}).get("user")

    def _fail(self) -> PlayerError:
        """Why no server answered: nothing listens there, or something refused us."""
        where = f"{self.endpoint} after {self.timeout:.1f} s"
        if not _listening(self.endpoint):
            msg = f"no zenstage server at {where} (start one with: zenstage serve WORLD)"
            return PlayerError("PlayerClient", msg)
        d = self.settings
        user = self._user()
        tls = d.get("transport", {}).get("link", {}).get("tls") or {}
        if user:
            why = f"the server refused the credentials of user {user!r} (wrong user or password?)"
        elif self.endpoint.startswith("tls/"):
            why = (
                "the TLS handshake failed: the server's certificate is not signed by our "
                "root_ca_certificate, or it refused ours"
                + ("" if tls.get("connect_certificate") else " (we offer none: mutual TLS?)")
            )
        else:
            why = (
                "the server there refused the session: it may want credentials "
                "(transport/auth/usrpwd), or TLS (connect with tls/HOST:PORT and its CA)"
            )
        return PlayerError("PlayerClient", f"cannot open a session at {where}: {why}")

    def open(self, client_id: str, deliver) -> None:
        self.client_id = client_id
        self.deliver = deliver
        deadline = time.monotonic() + self.timeout
        self.settings = _settings(self.endpoint, self.config_file)
        try:
            cfg = zconfig.build(self.settings, self.config_file)
        except zconfig.ConfigError as e:
            raise PlayerError("PlayerClient", str(e)) from None
        while True:
            try:
                self.session = zenoh.open(cfg)
                _OPEN.add(self)
                break
            except Exception:
                if time.monotonic() >= deadline:
                    raise self._fail() from None
                time.sleep(0.1)
        servers: list[str] = []
        while True:
            left = max(0.05, deadline - time.monotonic())
            replies = self.session.liveliness().get("*/alive/server", timeout=min(left, 0.5))
            servers = sorted({wire.parse_key(str(r.ok.key_expr)).prefix for r in replies if r.ok})
            if (self.name and self.name in servers) or (not self.name and servers):
                break
            if time.monotonic() >= deadline:
                self.close()
                if servers and self.name:
                    raise PlayerError(
                        "PlayerClient",
                        f'no server named "{self.name}" at {self.endpoint} '
                        f"(serving: {', '.join(servers)})",
                    )
                raise self._fail()
        if not self.name:
            if len(servers) > 1:
                self.close()
                raise PlayerError(
                    "PlayerClient",
                    f"several servers at {self.endpoint} ({', '.join(servers)}): pass name=",
                )
            self.prefix = servers[0]
        self._alive.set()
        self._entities.append(
            self.session.liveliness().declare_subscriber(
                wire.server_token(self.prefix), self._on_server_token
            )
        )

    def _on_server_token(self, sample: zenoh.Sample) -> None:
        if sample.kind == zenoh.SampleKind.DELETE:
            self._alive.clear()
            self.deliver(wire.clock_key(self.prefix), b"")  # wake a waiting Read
            self._wake()

    def subscribe(self, robot: str, sync: bool) -> None:
        """Queue the robot's bundles for :meth:`pump` (read in the reading thread: no hand-off
        from a Zenoh thread to the reader a step, about 30 us less a round trip)."""
        s = self.session
        p = self.prefix
        self._bundle_key = wire.bundle_key(p, robot)
        self._bundles = s.declare_subscriber(
            self._bundle_key, zenoh.handlers.RingChannel(BUNDLE_QUEUE)
        )
        self._entities.append(self._bundles)
        threading.Thread(target=self._waker, name="zenstage-waker", daemon=True).start()
        self._ready_pub = s.declare_publisher(
            wire.ready_key(p, robot), congestion_control=zenoh.CongestionControl.BLOCK
        )
        self._token = s.liveliness().declare_token(wire.client_token(p, self.client_id, sync))

    def set_sync(self, robot: str, sync: bool) -> None:
        """Become a lockstep (or a passive) client: the server follows the liveliness token."""
        old = self._token
        self._unanswered = None
        self._token = self.session.liveliness().declare_token(
            wire.client_token(self.prefix, self.client_id, sync)
        )
        if old is not None:
            old.undeclare()

    def request(self, key: str, payload: bytes, timeout: float) -> bytes:
        if not self.server_alive():
            raise PlayerError("PlayerClient", f"server {self.prefix} at {self.endpoint} is gone")
        replies = list(self.session.get(key, payload=payload, timeout=timeout))
        for r in replies:
            if r.ok is not None:
                return r.ok.payload.to_bytes()
            err = r.err.payload.to_bytes()
            try:
                text = wire.unpack(err).get("error", "error")
            except wire.WireError:  # not the server's answer but Zenoh's own error
                text = err.decode("utf-8", "replace")
                if text == ZENOH_TIMEOUT:
                    break
            raise PlayerError("PlayerClient", str(text))
        raise PlayerError("PlayerClient", f"no answer to {key} within {timeout:g} s")

    def command(self, key: str, payload: bytes) -> None:
        self.session.put(key, payload, congestion_control=zenoh.CongestionControl.BLOCK)

    def pump(self, timeout: float) -> None:
        """Deliver every queued bundle, first waiting up to about ``timeout`` s for one."""
        chan = self._bundles
        if chan is None:
            time.sleep(min(timeout, WAKE_SLICE))
            return
        if self._unanswered is not None and time.monotonic() >= self._unanswered[2]:
            self._check_heard()
        try:
            s = chan.try_recv()
            if s is None and timeout > 0:
                self._wake_at = time.monotonic() + timeout
                try:
                    s = chan.recv()  # releases the GIL; Ctrl-C still interrupts it
                finally:
                    self._wake_at = 0.0
            key = self._bundle_key  # the subscriber's own key, which has no wildcard
            while s is not None:
                payload = s.payload.to_bytes()
                if payload:  # an empty one is the waker's
                    self._unanswered = None
                    self.deliver(key, payload)
                s = chan.try_recv()
        except zenoh.ZError:  # closed meanwhile
            return

    def _waker(self) -> None:
        """End a pump's wait at its time: an empty sample on its own key, this session only."""
        while not self._closed.wait(WAKE_SLICE):
            t = self._wake_at
            if t and time.monotonic() >= t:
                self._wake_at = 0.0
                self._wake()

    def _wake(self) -> None:
        if self._bundles is None or self.session is None:
            return
        with contextlib.suppress(Exception):
            self.session.put(
                self._bundle_key, b"", allowed_destination=zenoh.Locality.SESSION_LOCAL
            )

    def ready(self, tick: int, cmds: list[tuple[str, bytes]]) -> None:
        # (key, payload) pairs go as they are: msgpack writes a tuple as the list it decodes to
        payload = wire.pack({"client": self.client_id, "tick": tick, "cmds": cmds})
        self._ready_pub.put(payload)
        self._unanswered = (tick, payload, time.monotonic() + HEARD_CHECK_S, False)

    def _check_heard(self) -> None:
        """Did the server get our last ready mark? Zenoh's access control drops a denied put
        without a word, and the server would wait for us until Read's timeout: ask it (a
        query, which the rules allow), send once more, then say we are refused."""
        tick, payload, _, resent = self._unanswered
        self._unanswered = None
        try:
            key = wire.sim_request_key(self.prefix, wire.SIM_STATS)
            stats = wire.unpack(self.request(key, wire.pack({}), HEARD_CHECK_S))
            mark = stats["sync_clients"].get(self.client_id)
        except (PlayerError, wire.WireError, KeyError, AttributeError):
            return  # no answer to go by: Read's own timeouts still hold
        if stats.get("tick") != tick or mark is None or mark >= tick:
            return  # it has our mark, has moved on, or is not waiting for us
        if not resent:  # lost on the way? once more
            self._ready_pub.put(payload)
            self._unanswered = (tick, payload, time.monotonic() + HEARD_RECHECK_S, True)
            return
        user = self._user()
        who = f"user {user!r}" if user else "this client"
        raise PlayerError(
            "PlayerClient::Read()",
            f"refused by the server's access control: it never receives our ready marks on "
            f"{self._ready_pub.key_expr}, so its clock waits for us (may {who} drive "
            f"{wire.parse_key(str(self._ready_pub.key_expr)).robot}?)",
        )

    def server_alive(self) -> bool:
        """False once the server's token is gone or (the server being our router) the link is.

        A server killed outright never deletes its token for us: our only router vanished
        with it, so the link's loss is what tells.
        """
        if (
            self._alive.is_set()
            and self.session is not None
            and not self.session.info.routers_zid()
        ):
            self._alive.clear()
        return self._alive.is_set()

    def close(self) -> None:
        self._closed.set()
        if self.session is None:
            return
        with contextlib.suppress(Exception):
            if self._token is not None:
                self._token.undeclare()
        with contextlib.suppress(Exception):
            self.session.close()
        self.session = None
        self._alive.clear()
        _OPEN.discard(self)
