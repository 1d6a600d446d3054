"""The paper's STL controller as a baseline policy through the Gymnasium environment.

    python -m zenstage.client.examples.gym_stl_baseline [--world worlds/s1.world] [--seed 1]
        [--mode idiotypic|rl|single|random]

The idiotypic network (or ``--mode``'s selection) drives the robot, but every control cycle
goes through ``env.step(action)``: the platform module's wheel speeds become the environment's
normalised (v, omega) action, and the observations, rewards and episode end are the
environment's. Compare its return with an RL agent's on the same seeds (see ``gym_ppo.py``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from zenstage.client import gym as gymenv
from zenstage.client.platforms.pioneer import PioneerRobot, wheel_speeds_to_velocity
from zenstage.client.stl import loop
from zenstage.client.stl import params as params_mod
from zenstage.client.stl.network import IDIOTYPIC, MODES

#: The shipped genome (``genomes/epuck-evolved.txt`` beside ``client/``).
GENOME = Path(__file__).resolve().parents[2] / "genomes" / "epuck-evolved.txt"


class EnvPioneer(PioneerRobot):
    """The Pioneer platform module on an environment: a cycle's read is ``env.step``."""

    def __init__(self, env: gymenv.NavigateEnv, params) -> None:
        super().__init__(env.client, params)
        self.env = env
        self.action = np.zeros(2, np.float32)
        self.total = 0.0
        self.steps = 0

    def _read(self) -> None:
        if self.steps:  # the reset already read the first step
            _, r, _, _, _ = self.env.step(self.action)
            self.total += r
        self.steps += 1

    def Execute(self, left: float, right: float) -> None:
        v, w = wheel_speeds_to_velocity(left, right, self.params.pioneer)
        (vlo, vhi), (wlo, whi) = self.env.velocity_bounds
        self.action = np.array(
            [v / vhi if v >= 0 else -v / vlo, w / whi if w >= 0 else -w / wlo], np.float32
        ).clip(-1, 1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--world", default="worlds/s1.world")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--mode", default=IDIOTYPIC, choices=MODES)
    a = ap.parse_args()
    env = gymenv.NavigateEnv(a.world, "r0")
    env.reset(seed=a.seed)
    p = params_mod.load(None)
    bot = EnvPioneer(env, p)
    out = loop.run(bot, str(GENOME), p, a.mode, a.seed)
    print(f"STL ({a.mode}) through the environment: {out.status} at {out.task_time:.1f} s, "
          f"return {bot.total:.2f} over {bot.steps} steps")  # fmt: skip
    env.close()


if __name__ == "__main__":
    main()
