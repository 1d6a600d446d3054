"""``zenstage bench ...``: figures and ratios against a baseline measured in the same run.

Absolute times drift on shared machines; ratios measured side by side hold. The benchmarks are
this folder's modules (``sim.py``: the simulation step and the sensors; ``stage.py``: Stage's
own three worlds; ``loop.py``: lockstep over Zenoh, the soak, the view, the Gym env;
``runs.py``: the evolution and the experiment; ``stl.py``: the STL controller's CPU time;
``startup.py``: a fresh command's start-up); this module is the command's option, their table
and their printers, and imports each only when it runs.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys

from ...client.options import count
from ..common import Command


def _print_step(res: dict) -> None:
    for c in res["cases"]:
        print(
            f"{c['robots']:5d} robots: {c['x_real_time']:9.1f} x real time "
            f"({c['steps_per_s']:.0f} steps/s), baseline without broad phase "
            f"{c['baseline_no_broadphase_x_real_time']:.1f} x  -> {c['speedup_vs_baseline']}x"
        )
    t = res["target"]  # the printed target is the checked one
    print(
        f"target: {t['robots']} robots >= {t['x_real_time_min']}x real time: "
        f"{'met' if t['met'] else 'NOT met'}"
    )


def _print_sensors(res: dict) -> None:
    for c in res["cases"]:
        print(
            f"{c['case']:28s} {c['x_real_time']:9.1f} x real time, pymunk ray by ray "
            f"{c['baseline_pymunk_ray_by_ray_x_real_time']:.2f} x -> "
            f"{c['speedup_vs_baseline']}x; peak {c['peak_rss_mb']} MB"
        )
    for k, v in res["targets"].items():
        print(f"target {k}: {v}")


def _print_fields(res: dict) -> None:
    for k, v in res.items():
        print(f"{k}: {v}")


def _run_loop(steps: int) -> dict:
    from .loop import bench_loop

    return bench_loop(steps)


def _run_view(steps: int) -> dict:
    from .loop import bench_view

    return bench_view(steps)


def _run_gym(steps: int) -> dict:
    from .loop import bench_gym

    return bench_gym(steps)


def _run_soak(steps: int) -> dict:
    from .loop import soak

    return soak(10, steps or 100_000)


def _run_stl(steps: int) -> dict:
    from .stl import bench_stl

    return bench_stl()


def _run_evolve(steps: int) -> dict:
    from .runs import bench_evolve

    return bench_evolve(steps)


def _run_experiment(steps: int) -> dict:
    from .runs import bench_experiment

    return bench_experiment(steps)


def _run_step(steps: int) -> dict:
    from .sim import bench_step

    return bench_step(steps)


def _run_startup(steps: int) -> dict:
    from .startup import bench_startup

    return bench_startup(steps)


def _print_startup(res: dict) -> None:
    for name, c in res["cases"].items():
        print(f"{name:28s} {c['wall_s']:6.3f} s wall, {c['cpu_s']:6.3f} s CPU (median)")
    t = res.get("target")
    if t:
        met = "met" if t["got"] <= t["sim_stage_simple_wall_s_max"] else "NOT met"
        print(f"target: Stage's simple.world <= {t['sim_stage_simple_wall_s_max']} s: {met}")


def _run_stage(steps: int) -> dict:
    from .stage import bench_stage

    return bench_stage(steps)


def _print_stage(res: dict) -> None:
    for name, c in res["cases"].items():
        print(
            f"{name:9s} {c['robots']:5d} robots, {c['rays_per_step']:6d} rays: "
            f"{c['x_real_time']:8.1f} x real time on {c['threads']} threads, "
            f"{c['baseline_1_thread_x_real_time']:8.1f} x on 1 -> {c['speedup_vs_baseline']}x"
        )
    print(f"beside Stage itself: {res['side_by_side']}")


def _run_sensors(steps: int) -> dict:
    from .sim import bench_sensors

    return bench_sensors(steps)


#: benchmark name -> (run(steps) -> figures, print figures for a person)
BENCHMARKS = {
    "step": (_run_step, _print_step),
    "sensors": (_run_sensors, _print_sensors),
    "startup": (_run_startup, _print_startup),
    "stage": (_run_stage, _print_stage),
    "loop": (_run_loop, _print_fields),
    "soak": (_run_soak, _print_fields),
    "view": (_run_view, _print_fields),
    "gym": (_run_gym, _print_fields),
    "stl": (_run_stl, _print_fields),
    "evolve": (_run_evolve, _print_fields),
    "experiment": (_run_experiment, _print_fields),
}


def main(args: argparse.Namespace) -> int:
    # SIGTERM unwinds like Ctrl-C, so the servers and clients a benchmark started are stopped
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(128 + signal.SIGTERM))
    run, show = BENCHMARKS[args.what]
    res = run(args.steps)
    if args.json:
        print(json.dumps(res))
    else:
        show(res)
    return 0


def add_bench(command: Command) -> None:
    b = command("bench", "benchmarks: figures and ratios against a baseline of the same run")
    b.add_argument(
        "what",
        choices=list(BENCHMARKS),
        help="what to measure",
    )
    b.add_argument("--json", action="store_true", help="print one JSON object")
    b.add_argument(
        "--steps",
        type=count,
        default=0,
        help="steps per case, or rounds of start-ups for startup (0: automatic)",
    )
    b.set_defaults(func=main)
