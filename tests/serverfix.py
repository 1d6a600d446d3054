"""A real ``zenstage serve`` subprocess on loopback, for the device-server tests.

``serve(world, *args)`` starts ``python -m zenstage.tools.cli serve WORLD --listen
tcp/127.0.0.1:<free port> ARGS``, waits (with a timeout) for its ``zenstage serve: ready`` line
and yields a :class:`Served`; on leaving, the process is stopped (SIGTERM, then SIGKILL) and
reaped, whatever happened. The ``server`` fixture (import ``server_fixture``) hands out such
servers and stops them all at the end of the test; ``spawn`` (import ``spawn_fixture``) starts
any other helper process the same way. Every wait here has a timeout, so nothing can hang.
"""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
ZENSTAGE = [sys.executable, "-m", "zenstage.tools.cli"]
READY_LINE = "zenstage serve: ready"
#: Chosen: a server loads its world and opens Zenoh in about a second; allow for a busy CI box.
READY_TIMEOUT = 30.0
#: Chosen: how long a stopped process gets to exit before SIGKILL, and to be reaped after it;
#: also how long a paused one gets to have stopped every thread.
STOP_TIMEOUT = 5.0
#: A thread's states (``/proc/PID/task/TID/stat``) that run no code: stopped, traced, dead.
NOT_RUNNING = "tTZX"


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Proc:
    """A child process whose stdout and stderr are collected by reader threads (never block)."""

    def __init__(self, argv: list[str], cwd: Path = ROOT) -> None:
        self.argv = argv
        self.popen = subprocess.Popen(
            argv,
            cwd=cwd,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            bufsize=1,
        )
        self.out: list[str] = []
        self.err: list[str] = []
        self._changed = threading.Condition()
        self._readers = [
            threading.Thread(target=self._pump, args=(self.popen.stdout, self.out), daemon=True),
            threading.Thread(target=self._pump, args=(self.popen.stderr, self.err), daemon=True),
        ]
        for t in self._readers:
            t.start()

    def _pump(self, stream, lines: list[str]) -> None:
        for line in stream:
            with self._changed:
                lines.append(line.rstrip("\n"))
                self._changed.notify_all()
        with self._changed:
            self._changed.notify_all()

    @property
    def pid(self) -> int:
        return self.popen.pid

    def alive(self) -> bool:
        return self.popen.poll() is None

    def wait_line(self, text: str, timeout: float) -> bool:
        """True once a stdout line contains ``text``; False on timeout or if the process ends."""
        deadline = time.monotonic() + timeout
        with self._changed:
            while True:
                if any(text in line for line in self.out):
                    return True
                left = deadline - time.monotonic()
                if left <= 0 or (not self.alive() and not any(t.is_alive() for t in self._readers)):
                    return False
                self._changed.wait(min(left, 0.1))

    def wait(self, timeout: float) -> int:
        """Exit code (raises subprocess.TimeoutExpired after ``timeout``)."""
        rc = self.popen.wait(timeout)
        for t in self._readers:
            t.join(STOP_TIMEOUT)
        return rc

    def thread_states(self) -> str:
        """Each thread's state letter (Linux's ``/proc``), as ``ps`` shows it: R, S, T..."""
        states = []
        for tid in os.listdir(f"/proc/{self.pid}/task"):
            try:
                with open(f"/proc/{self.pid}/task/{tid}/stat") as f:
                    stat = f.read()
            except OSError:  # the thread ended meanwhile
                continue
            states.append(stat[stat.rindex(")") + 2])  # the name, in parentheses, may hold ") "
        return "".join(states)

    def pause(self) -> None:
        """SIGSTOP, returning only once every thread of the process has stopped.

        ``kill`` returns before that: Linux hands a process's SIGSTOP to one thread, which stops
        the others when it next runs, and on a busy machine that can take long enough for the
        others (Zenoh's, the server's query handlers) to answer a query sent meanwhile (a
        query sent as ``kill`` returned was answered 9 times in 30 beside one busy loop)."""
        os.kill(self.pid, signal.SIGSTOP)
        deadline = time.monotonic() + STOP_TIMEOUT
        while not all(s in NOT_RUNNING for s in self.thread_states()):
            if time.monotonic() > deadline:
                raise RuntimeError(
                    f"{self.argv[:4]} not stopped {STOP_TIMEOUT:g} s after SIGSTOP "
                    f"(threads: {self.thread_states()})"
                )
            time.sleep(0.001)

    def resume(self) -> None:
        """SIGCONT: a paused process runs again."""
        os.kill(self.pid, signal.SIGCONT)

    def kill9(self) -> None:
        with contextlib.suppress(ProcessLookupError):
            self.popen.kill()

    def stop(self) -> None:
        """SIGTERM, then SIGKILL if it lingers; always reaped."""
        if self.alive():
            with contextlib.suppress(ProcessLookupError):
                self.popen.terminate()
            try:
                self.popen.wait(STOP_TIMEOUT)
            except subprocess.TimeoutExpired:
                self.kill9()
        with contextlib.suppress(subprocess.TimeoutExpired):
            self.popen.wait(STOP_TIMEOUT)
        for t in self._readers:
            t.join(STOP_TIMEOUT)

    def output(self) -> str:
        return "\n".join(["--- stdout", *self.out, "--- stderr", *self.err])


class Served:
    """A running server: its endpoint, port and process (``endpoint, proc = served`` works)."""

    def __init__(self, endpoint: str, port: int, proc: Proc) -> None:
        self.endpoint, self.port, self.proc = endpoint, port, proc

    def __iter__(self):
        return iter((self.endpoint, self.proc))


@contextlib.contextmanager
def serve(
    world: str | Path, *args: str, timeout: float = READY_TIMEOUT, protocol: str = "tcp"
) -> Iterator[Served]:
    """Start ``zenstage serve WORLD`` on a free loopback port; stopped on leaving."""
    port = free_port()
    endpoint = f"{protocol}/127.0.0.1:{port}"
    proc = Proc([*ZENSTAGE, "serve", str(world), "--listen", endpoint, "-q", *args])
    try:
        if not proc.wait_line(READY_LINE, timeout):
            raise RuntimeError(
                f"zenstage serve {world} not ready after {timeout:g} s\n{proc.output()}"
            )
        yield Served(endpoint, port, proc)
    finally:
        proc.stop()


@pytest.fixture(name="server")
def server_fixture() -> Iterator:
    """``server(WORLD, *ARGS)`` -> a :class:`Served`; every server is stopped after the test."""
    with contextlib.ExitStack() as stack:
        yield lambda world, *args, **kw: stack.enter_context(serve(world, *args, **kw))


@pytest.fixture(name="spawn")
def spawn_fixture() -> Iterator:
    """``spawn(ARGV)`` -> a :class:`Proc`; every process is stopped after the test."""
    procs: list[Proc] = []

    def start(argv: list[str]) -> Proc:
        procs.append(Proc(argv))
        return procs[-1]

    try:
        yield start
    finally:
        for p in procs:
            p.stop()
