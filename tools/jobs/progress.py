"""A terminal line for long runs: sim time, steps per second and the multiple of real time.

``zenstage sim`` and ``zenstage serve`` show it on stderr when stderr is a terminal (or with
``--progress``); pipes and logs get nothing. It is drawn by tqdm, at most every
``REFRESH_S`` of wall time, and costs the loop one clock read per step. Without a line to
draw, tqdm is not even imported (its import and its multiprocessing lock: 20-40 ms of a start).
"""

from __future__ import annotations

import sys
import threading
import time

#: Chosen: the line is redrawn at most this often (s of wall time).
REFRESH_S = 0.5


def wanted(flag: bool | None) -> bool:
    """``--progress`` / ``--no-progress`` if given, else whether stderr is a terminal."""
    return sys.stderr.isatty() if flag is None else flag


class RunProgress:
    """One progress line; ``update(steps, sim_time)`` from the loop, ``close()`` at the end."""

    def __init__(self, interval_sim: float, total_steps: int | None = None, enabled=True) -> None:
        self.interval_sim = interval_sim
        self.enabled = enabled
        self.t0 = self._last = time.perf_counter()
        self._steps0 = 0
        if not enabled:
            return
        from tqdm import tqdm

        self.bar = tqdm(
            total=total_steps,
            unit="step",
            file=sys.stderr,
            disable=not enabled,
            dynamic_ncols=True,
            mininterval=REFRESH_S,
            bar_format="{l_bar}{bar}| {n_fmt}/{total_fmt} [{elapsed}<{remaining}{postfix}]"
            if total_steps
            else "{n_fmt} steps [{elapsed}{postfix}]",
        )

    def update(self, steps: int, sim_time: float, note: str = "") -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if now - self._last < REFRESH_S:
            return
        rate = (steps - self._steps0) / max(now - self._last, 1e-9)
        self._last, self._steps0 = now, steps
        self._show(steps, sim_time, rate, note)

    def _show(self, steps: int, sim_time: float, rate: float, note: str) -> None:
        tail = f", {note}" if note else ""
        self.bar.set_postfix_str(
            f"sim {sim_time:.1f} s, {rate:,.0f} steps/s, {rate * self.interval_sim:,.1f}x "
            f"real time{tail}",
            refresh=False,
        )
        self.bar.update(steps - self.bar.n)

    def close(self, steps: int | None = None, sim_time: float | None = None) -> None:
        """End the line; given the loop's last count and sim time, with the whole run's rate."""
        if not self.enabled:
            return
        if steps is not None:
            rate = steps / max(time.perf_counter() - self.t0, 1e-9)
            self._show(steps, sim_time if sim_time is not None else 0.0, rate, "")
        self.bar.close()


def watch(world, stop: threading.Event, enabled: bool, note=lambda: "") -> threading.Thread:
    """A daemon thread drawing ``world``'s progress until ``stop`` is set (for ``serve``)."""

    def loop() -> None:
        p = RunProgress(world.interval_sim, None, enabled)
        try:
            while not stop.wait(REFRESH_S):
                p.update(world.step_count, world.time, note())
        finally:
            p.close()

    t = threading.Thread(target=loop, name="progress", daemon=True)
    t.start()
    return t
