"""What a run of the STL controller did, cycle by cycle, summed up: a ``trace`` for the loop.

The transfer experiment's table says whether a robot got to the goal; these figures say why it
did not. Per run (``Diagnostics.summary()``):

- ``antigens``: share of cycles per antigen (file codes 0..7);
- ``types``: share of cycles per behaviour type T of the executed behaviour (1..6);
- ``sets``: share of cycles per antibody (behaviour set) executed;
- ``switches_per_min``: antibody changes per minute of sim time;
- ``stalled_s``: sim time the robot spent stalled (a move refused: pushing against something);
- ``pinned``: the run ended with the robot stalled in at least ``PINNED_SHARE`` of the cycles of
  its last ``PINNED_WINDOW_S`` seconds;
- ``seen``: share of cycles with the target in view;
- ``zero_match``: share of cycles whose executed antibody had a score below ``ZERO_SCORE`` for
  the cycle's antigen (it was chosen although reinforcement had found it useless).

Route progress needs the world (a shortest path to the goal) and is added by the tools from the
robot's path (``tools/experiment/runs.py``).
"""

from __future__ import annotations

from collections import deque

from .antigens import N_ANTIGENS, TARGET_SEEN
from .genome import TYPE_MAX
from .loop import Cycle

#: The window at the end of a run (s of sim time) and the share of its cycles stalled that
#: make the run "end pinned". Chosen: half a minute held against a wall is not a passing bump.
PINNED_WINDOW_S = 30.0
PINNED_SHARE = 0.5
#: A score below this (of 0..100) is "about zero": reinforcement found the behaviour useless.
ZERO_SCORE = 1.0


class Diagnostics:
    """A ``trace`` for :func:`client.stl.loop.run` that counts what each cycle did."""

    def __init__(self, n_sets: int = 0) -> None:
        self.cycles = 0
        self.antigens = [0] * N_ANTIGENS
        self.types = [0] * (TYPE_MAX + 1)
        self.sets: list[int] = [0] * n_sets
        self.switches = 0
        self.stalled = 0
        self.seen = 0
        self.zero = 0
        self.t0: float | None = None
        self.t1 = 0.0
        self.dt = 0.0
        self._last_set = -1
        self._last_time: float | None = None
        #: stall flags of the last PINNED_WINDOW_S (sim time, stalled)
        self._recent: deque[tuple[float, bool]] = deque()

    def __call__(self, c: Cycle) -> None:
        s = c.sensors
        self.cycles += 1
        self.antigens[c.antigen] += 1
        self.types[c.behaviour.T] += 1
        if c.antibody >= len(self.sets):
            self.sets.extend([0] * (c.antibody + 1 - len(self.sets)))
        self.sets[c.antibody] += 1
        if self._last_set >= 0 and c.antibody != self._last_set:
            self.switches += 1
        self._last_set = c.antibody
        if self._last_time is not None and s.time > self._last_time:
            self.dt = s.time - self._last_time
        self._last_time = s.time
        if self.t0 is None:
            self.t0 = s.time
        self.t1 = s.time
        self.stalled += bool(s.stalled)
        self.seen += c.antigen == TARGET_SEEN or bool(c.blob.seen)
        self.zero += c.match < ZERO_SCORE
        self._recent.append((s.time, bool(s.stalled)))
        while self._recent and self._recent[0][0] < s.time - PINNED_WINDOW_S:
            self._recent.popleft()

    def summary(self, reached_goal: bool = False) -> dict:
        """The run's figures (shares in 0..1, times in s); see the module text."""
        n = max(self.cycles, 1)
        minutes = max(self.t1 - (self.t0 or 0.0) + self.dt, 1e-9) / 60.0
        recent = [f for _, f in self._recent]
        pinned = (
            not reached_goal
            and len(recent) > 0
            and sum(recent) >= PINNED_SHARE * len(recent)
            and self.t1 - (self.t0 or 0.0) >= PINNED_WINDOW_S
        )
        return {
            "antigens": [round(k / n, 4) for k in self.antigens],
            "types": [round(k / n, 4) for k in self.types[1:]],
            "sets": [round(k / n, 4) for k in self.sets],
            "switches_per_min": round(self.switches / minutes, 2),
            "stalled_s": round(self.stalled * self.dt, 1),
            "pinned": bool(pinned),
            "seen": round(self.seen / n, 4),
            "zero_match": round(self.zero / n, 4),
        }
