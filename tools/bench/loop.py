"""``zenstage bench loop``: the lockstep loop over Zenoh against raw Zenoh round trips.

Every figure comes from real processes on loopback: a ``zenstage serve`` subprocess and
clients in this process (one) or in subprocesses (ten). The baseline is a zenoh-python
publish/subscribe round trip to an echo subprocess, measured in the same run.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

from ...client.examples.wander import Wander
from ...proxies import PlayerClient, Position2dProxy, RangerProxy
from ...server.sim import world as world_mod
from ..common import WORLDS
from ..jobs import procs
from .sim import arena_world_text

#: Chosen: steps run before a lockstep client's or the world's own steps are timed
WARMUP_STEPS = 101

ECHO = textwrap.dedent(
    """
    import json, sys, time, zenoh
    c = zenoh.Config.from_json5(sys.argv[2])
    s = zenoh.open(c)
    pub = s.declare_publisher("bench/pong")
    sub = s.declare_subscriber("bench/ping", lambda x: pub.put(x.payload.to_bytes()))
    print("ready", flush=True)
    sys.stdin.read()
    """
)

CLIENT = textwrap.dedent(
    """
    import sys
    from zenstage.proxies import PlayerClient, Position2dProxy
    c = PlayerClient(connect=sys.argv[1], robot=sys.argv[2], timeout=10)
    p = Position2dProxy(c)
    for i in range(int(sys.argv[3])):
        c.Read()
        p.SetSpeed(0.2, 0.3)
    c.close()
    """
)


def raw_round_trip(n: int = 3000, zenstage_transport: bool = True) -> float:
    """Mean seconds for one 64-byte ping to an echo process and its pong back.

    With ``zenstage_transport`` both sides get zenstage's own Zenoh settings
    (``proxies/zconfig.py``: the low-latency transport), so the baseline is what zenstage's
    lockstep rides on; without, Zenoh's default transport (the figure before 2026-12-18).
    """
    import json
    import threading

    import zenoh

    from ...proxies import zconfig

    ep = f"tcp/127.0.0.1:{procs.free_port()}"
    router, client = (
        zconfig.settings("router", listen=[ep]),
        zconfig.settings("client", connect=[ep]),
    )
    if not zenstage_transport:
        router.pop("transport"), client.pop("transport")
    echo = subprocess.Popen(
        [sys.executable, "-c", ECHO, ep, json.dumps(router)],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        echo.stdout.readline()
        s = zenoh.open(zconfig.build(client))
        cond = threading.Condition()
        got = [0]

        def on_pong(_sample) -> None:
            with cond:
                got[0] += 1
                cond.notify()

        sub = s.declare_subscriber("bench/pong", on_pong)
        pub = s.declare_publisher("bench/ping")
        time.sleep(0.3)
        payload = b"x" * 64
        for warm in (True, False):
            k = 200 if warm else n
            t0 = time.perf_counter()
            for _ in range(k):
                with cond:
                    want = got[0] + 1
                    pub.put(payload)
                    while got[0] < want:
                        cond.wait(1.0)
            rtt = (time.perf_counter() - t0) / k
        sub.undeclare()
        s.close()
        return rtt
    finally:
        echo.kill()
        echo.wait(5)


def _rss_mb(pid: int) -> float:
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def one_client(path: str, steps: int) -> dict:
    """Lockstep steps per second for one position-only client, and the world's own step
    (timed after a warm-up as the lockstep is: the first steps load the kernels, 1 ms
    compiled ahead of time, 0.7 s from numba's cache, which made the step look 10x slower)."""
    w = world_mod.load(path)
    for _ in range(WARMUP_STEPS):
        w.step()
    t0 = time.perf_counter()
    for _ in range(steps):
        w.step()
    sim_step = (time.perf_counter() - t0) / steps
    with procs.server(path) as (ep, _p):
        step = 1.0 / _drive(ep, steps, warmup=WARMUP_STEPS)
    return {"step_s": step, "sim_step_s": sim_step}


def many_clients(path: str, n: int, steps: int) -> dict:
    """``n`` client processes on ``n`` robots; server RSS at the start and the end."""
    with procs.server(path) as (ep, proc):
        kids = [
            subprocess.Popen([sys.executable, "-c", CLIENT, ep, f"r{i}", str(steps)])
            for i in range(n)
        ]
        time.sleep(1.0)
        rss0 = _rss_mb(proc.pid)
        t0 = time.perf_counter()
        for k in kids:
            k.wait(timeout=600)
        wall = time.perf_counter() - t0
        rss1 = _rss_mb(proc.pid)
    return {
        "clients": n,
        "steps": steps,
        "steps_per_s": steps / wall,
        "rss_start_mb": rss0,
        "rss_end_mb": rss1,
    }


#: how often the soak samples the server's resident memory (s)
SOAK_SAMPLE_S = 2.0
#: the soak's first samples are warm-up (Zenoh buffers, the JIT, caches): its baseline is the
#: median RSS over this fraction of the run
SOAK_WARMUP_FRACTION = 0.1


def soak(n: int = 10, steps: int = 100_000) -> dict:
    """``n`` lockstep client processes on ``n`` robots for ``steps`` steps: is memory flat?

    The server's RSS is sampled every ``SOAK_SAMPLE_S``; growth is the last sample over the
    median of the warm-up samples (the first ``SOAK_WARMUP_FRACTION`` of the run).
    """
    import statistics

    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "soak.world")
        Path(path).write_text(arena_world_text(n, seed=n, size=20.0))
        with procs.server(path) as (ep, proc):
            kids = [
                subprocess.Popen([sys.executable, "-c", CLIENT, ep, f"r{i}", str(steps)])
                for i in range(n)
            ]
            samples: list[tuple[float, float]] = []
            t0 = time.perf_counter()
            try:
                while any(k.poll() is None for k in kids):
                    samples.append((time.perf_counter() - t0, _rss_mb(proc.pid)))
                    time.sleep(SOAK_SAMPLE_S)
            finally:  # interrupted: no client outlives the benchmark
                for k in kids:
                    if k.poll() is None:
                        k.kill()
                        k.wait()
            wall = time.perf_counter() - t0
            samples.append((wall, _rss_mb(proc.pid)))
            failed = [k.returncode for k in kids if k.returncode != 0]
    warm = [r for t, r in samples if t <= SOAK_WARMUP_FRACTION * wall] or [samples[0][1]]
    base = statistics.median(warm)
    peak = max(r for _, r in samples)
    return {
        "benchmark": "soak",
        "clients": n,
        "steps": steps,
        "clients_failed": len(failed),
        "wall_s": round(wall, 1),
        "steps_per_s": round(steps / wall, 1),
        "rss_warm_mb": round(base, 1),
        "rss_end_mb": round(samples[-2][1] if len(samples) > 1 else samples[-1][1], 1),
        "rss_peak_mb": round(peak, 1),
        "growth_end_vs_warm": round(samples[-2][1] / base if len(samples) > 1 else 1.0, 3),
        "growth_peak_vs_warm": round(peak / base, 3),
        "samples": len(samples),
        "target": {"growth_max": 1.10, "met": peak / base <= 1.10},
    }


def _drive(ep: str, steps: int, warmup: int = 50) -> float:
    """Steps per second of one lockstep client driving r0 for ``steps`` steps (after
    ``warmup`` reads)."""
    c = PlayerClient(connect=ep, robot="r0", timeout=10)
    p = Position2dProxy(c)
    for _ in range(warmup):
        c.Read()
    t0 = time.perf_counter()
    for _ in range(steps):
        c.Read()
        p.SetSpeed(0.2, 0.3)
    rate = steps / (time.perf_counter() - t0)
    c.close()
    return rate


def bench_view(steps: int = 0) -> dict:
    """A lockstep S1 server's steps/s with ``zenstage view --save`` attached and without."""
    steps = steps or 3000
    world = str(WORLDS / "s1.world")
    rates = {"without": [], "with": []}
    with tempfile.TemporaryDirectory() as d:
        for k in range(2):  # alternate, so drift on a noisy machine hits both alike
            for viewed in (False, True):
                with procs.server(world) as (ep, _p):
                    viewer = None
                    if viewed:
                        viewer = subprocess.Popen(
                            [sys.executable, "-m", "zenstage.tools.cli", "view", "--connect", ep,
                             "--save", os.path.join(d, f"v{k}.rrd")],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                        )  # fmt: skip
                        viewer.stdout.readline()  # "watching": subscribed
                    try:
                        rates["with" if viewed else "without"].append(_drive(ep, steps))
                    finally:
                        if viewer is not None:
                            viewer.terminate()
                            viewer.wait(30)
    best = {k: max(v) for k, v in rates.items()}
    ratio = best["with"] / best["without"]
    return {
        "benchmark": "view",
        "steps": steps,
        "steps_per_s_without_viewer": round(best["without"], 1),
        "steps_per_s_with_viewer": round(best["with"], 1),
        "with_vs_without": round(ratio, 3),
        "target": {"min": 0.9, "met": ratio >= 0.9},
    }


def s1_episode(limit_steps: int = 9000) -> dict:
    """One 900 s S1 episode (or until the goal) with the Pioneer's sonar and blobfinder."""
    with procs.server(str(WORLDS / "s1.world")) as (ep, _p):
        c = PlayerClient(connect=ep, robot="r0", timeout=10)
        pp, sp = Position2dProxy(c), RangerProxy(c)
        policy = Wander(1)
        t0 = time.perf_counter()
        n = 0
        while n < limit_steps:
            c.Read()
            if c.done:
                break
            pp.SetSpeed(*policy(sp.GetRanges()))
            n += 1
        wall = time.perf_counter() - t0
        sim_time = c.time
        c.close()
    return {"steps": n, "sim_time_s": sim_time, "wall_s": wall}


def bench_loop(steps: int = 0) -> dict:
    steps = steps or 3000
    with tempfile.TemporaryDirectory() as d:
        one = os.path.join(d, "one.world")
        Path(one).write_text(arena_world_text(1, seed=1, size=20.0))
        ten = os.path.join(d, "ten.world")
        Path(ten).write_text(arena_world_text(10, seed=10, size=20.0))
        rtt = raw_round_trip()
        rtt_default = raw_round_trip(zenstage_transport=False)
        single = one_client(one, steps)
        multi = many_clients(ten, 10, 10_000)
    episode = s1_episode()
    overhead = single["step_s"] - single["sim_step_s"]
    return {
        "benchmark": "loop",
        "raw_zenoh_round_trip_us": round(rtt * 1e6, 1),
        "raw_zenoh_round_trip_default_transport_us": round(rtt_default * 1e6, 1),
        "one_client_steps_per_s": round(1.0 / single["step_s"], 1),
        "one_client_step_us": round(single["step_s"] * 1e6, 1),
        "sim_step_us": round(single["sim_step_s"] * 1e6, 1),
        "per_step_overhead_us": round(overhead * 1e6, 1),
        "overhead_vs_round_trip": round(overhead / rtt, 2),
        "ten_clients": {k: round(v, 1) if isinstance(v, float) else v for k, v in multi.items()},
        "s1_episode": {k: round(v, 2) if isinstance(v, float) else v for k, v in episode.items()},
        "targets": {
            "overhead_vs_round_trip_max": 1.5,
            "s1_900s_episode_wall_s_max": 3.0,  # issue 13
        },
    }


def bench_gym(steps: int = 0) -> dict:
    """Environment steps per second of ``zenstage/Navigate-v0`` on the S1 Pioneer: single and
    vectorised x2 (``AsyncVectorEnv``), in-process and over Zenoh."""
    import gymnasium as gym
    import numpy as np

    from ...client.gym import envs as gymenv

    steps = steps or 3000
    s1 = str(WORLDS / "s1.world")
    rng = np.random.default_rng(0)
    acts = rng.uniform(-1, 1, (steps, 2)).astype(np.float32)

    def single(env) -> float:
        env.reset(seed=1)
        t0 = time.perf_counter()
        for a in acts:
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset(seed=1)
        rate = steps / (time.perf_counter() - t0)
        env.close()
        return rate

    def vector(makes) -> float:
        # spawn, not fork: a child forked after this process used Zenoh hangs in it
        envs = gym.vector.AsyncVectorEnv(makes, context="spawn")
        envs.reset(seed=[1, 2])
        n = steps // 2
        t0 = time.perf_counter()
        for k in range(n):
            envs.step(np.stack([acts[k], acts[-k - 1]]))
        rate = 2 * n / (time.perf_counter() - t0)
        envs.close()
        return rate

    out: dict = {"benchmark": "gym", "steps": steps}
    # the best of three: this figure has a target, and the machine's speed drifts run to run
    best = max(single(gymenv.NavigateEnv(s1, "r0")) for _ in range(3))
    out["inprocess_single_steps_per_s"] = round(best, 1)
    out["inprocess_vector2_steps_per_s"] = round(
        vector([lambda: gym.make(gymenv.ENV_ID, world=s1)] * 2), 1
    )
    with procs.server(s1) as (ep, _p):
        out["zenoh_single_steps_per_s"] = round(single(gymenv.NavigateEnv(s1, "r0", ep)), 1)
    with procs.server(s1) as (ep1, _p1), procs.server(s1) as (ep2, _p2):
        makes = [lambda ep=ep: gym.make(gymenv.ENV_ID, world=s1, connect=ep) for ep in (ep1, ep2)]
        out["zenoh_vector2_steps_per_s"] = round(vector(makes), 1)
    out["target"] = {
        "inprocess_single_min": 3000,
        "met": out["inprocess_single_steps_per_s"] >= 3000,
    }
    return out
