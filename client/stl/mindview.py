"""The controller's mind in Rerun: why the robot turns, on the world's sim-time timeline.

``zenstage run stl ... --view URL | --save FILE.rrd`` traces every cycle into a Rerun
recording: the antigen, the chosen antibody (behaviour set) and its behaviour, the reward, the
concentrations, the chosen set's P row and the wheel speeds, under ``mind/<robot>/``. With
``--view`` it streams to the viewer that ``zenstage view --web`` started (the URL it prints),
into the same recording as the world (the recording id is the server's prefix), so the world
and the mind share one timeline. Rerun is optional (``zenstage[view]``).
"""

from __future__ import annotations

from .antigens import NAMES as ANTIGENS
from .behaviours import NAMES as BEHAVIOURS
from .loop import Cycle

#: the Rerun timeline both the world view and the mind log on
TIMELINE = "sim_time"


def recording_id(prefix: str) -> str:
    """The Rerun recording id of a server's world (``zenstage view`` uses the same)."""
    return f"zenstage-{prefix}"


class MindLog:
    """A ``trace`` for :func:`zenstage.client.stl.loop.run` that logs each cycle to Rerun."""

    def __init__(self, rec, robot: str) -> None:
        self.rec = rec
        self.base = f"mind/{robot}"
        self.last: tuple[int, int] | None = None
        self.cycles = 0

    def __call__(self, c: Cycle) -> None:
        import rerun as rr

        rec, base = self.rec, self.base
        rec.set_time(TIMELINE, duration=float(c.sensors.time))
        rec.log(f"{base}/antigen", rr.Scalars(float(c.antigen)))
        rec.log(f"{base}/antibody", rr.Scalars(float(c.antibody)))
        rec.log(f"{base}/reward", rr.Scalars(float(c.reward)))
        rec.log(f"{base}/wheels/left", rr.Scalars(float(c.wheels[0])))
        rec.log(f"{base}/wheels/right", rr.Scalars(float(c.wheels[1])))
        rec.log(f"{base}/concentrations", rr.BarChart(list(map(float, c.net.c))))
        rec.log(f"{base}/P", rr.BarChart(list(map(float, c.net.P[c.antibody]))))
        now = (c.antigen, c.antibody)
        if now != self.last:
            rec.log(
                f"{base}/choices",
                rr.TextLog(
                    f"{ANTIGENS[c.antigen]}: set {c.antibody} ({BEHAVIOURS.get(c.behaviour.T, '?')}"
                    f", match {c.match:.0f})"
                ),
            )
            self.last = now
        self.cycles += 1


def open_stream(prefix: str, view: str | None, save: str | None):
    """A Rerun recording stream to a viewer's gRPC URL (``view``) and/or a file (``save``)."""
    import rerun as rr

    rec = rr.RecordingStream("zenstage", recording_id=recording_id(prefix))
    if save:
        rec.save(save)
    if view:
        rec.connect_grpc(view)
    return rec
