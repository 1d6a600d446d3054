"""What a ``PlayerClient`` has received and not read yet: each device's newest data and the
newest clock of its robot, under one condition (the transport's thread delivers, ``Read`` waits
on it). A message that is not for this robot, or does not decode, is dropped."""

from __future__ import annotations

import threading
from collections.abc import Iterable

from . import wire


class Inbox:
    """The newest data per device and the newest clock, kept by tick."""

    def __init__(self) -> None:
        self.cond = threading.Condition()
        self.devices: dict[tuple[str, int], dict] = {}
        self.clock: dict | None = None
        #: whose device data is kept: None until the client has chosen its robot
        self.robot: str | None = None

    def deliver(self, key: str, payload: bytes) -> None:
        """A data or clock message from the transport (its thread), or a snapshot's."""
        try:
            msg = wire.unpack(payload, key)
        except wire.WireError:
            with self.cond:  # e.g. the transport waking a Read whose server went away
                self.cond.notify_all()
            return
        k = wire.parse_key(key)
        if k.kind == wire.K_BUNDLE:
            self.deliver_bundle(msg)
            return
        with self.cond:
            if k.kind == wire.K_CLOCK:
                if self.clock is None or msg.get("tick", -1) >= self.clock.get("tick", -1):
                    self.clock = msg
            elif k.kind == wire.K_DEVICE and k.leaf == "data" and k.robot == self.robot:
                try:
                    d = wire.parse_device_key(key)
                except wire.WireError:
                    return
                self.store((d.interface, d.index), msg)
            else:
                return
            self.cond.notify_all()

    def deliver_bundle(self, msg: dict) -> None:
        """A robot's whole step in one message: every device's data and the clock.

        One pass, no copies: the decoded message is this step's alone, so its clock and device
        maps are kept as they are (a step's Read adopts them)."""
        try:
            decoded = [((str(i), int(n)), m) for i, n, m in msg.get("devices", [])]
            clock = msg["clock"]
            clock["v"] = wire.SCHEMA_VERSION
        except (KeyError, TypeError, ValueError):
            return
        for _, m in decoded:
            if not isinstance(m, dict):
                return
        devices = self.devices
        with self.cond:
            for dev, m in decoded:  # as store(), inline: a step passes here once per device
                old = devices.get(dev)
                if old is None or m.get("tick", -1) >= old.get("tick", -1):
                    devices[dev] = m
            if self.clock is None or clock.get("tick", -1) >= self.clock.get("tick", -1):
                self.clock = clock
            self.cond.notify_all()

    def store(self, dev: tuple[str, int], msg: dict) -> None:
        """Keep a device's newest data: a resync answer arriving late must not replace a newer
        step (the caller holds the lock)."""
        old = self.devices.get(dev)
        if old is None or msg.get("tick", -1) >= old.get("tick", -1):
            self.devices[dev] = msg

    def ready_for(self, target: int, devices: Iterable[tuple[str, int]]) -> bool:
        """Whether the clock and each of ``devices`` (interface, index) have reached step
        ``target`` (the caller holds the lock)."""
        c = self.clock
        if c is None or c.get("tick", -1) < target:
            return False
        have = self.devices
        for dev in devices:
            m = have.get(dev)
            if m is None or m.get("tick", -1) < target:
                return False
        return True
