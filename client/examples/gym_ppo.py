"""Train a small PPO agent on zenstage/Navigate-v0 with Stable-Baselines3 (an example).

    pip install stable-baselines3   # and torch (CPU is enough)
    python -m zenstage.client.examples.gym_ppo [--world worlds/s1.world] [--steps 5000]

Not part of the test suite: a few thousand steps show the wiring, not a navigator.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import zenstage.client.gym  # noqa: F401  (registers zenstage/Navigate-v0)
from gymnasium.wrappers import FlattenObservation


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--world", default="worlds/s1.world")
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    from stable_baselines3 import PPO

    env = FlattenObservation(gym.make("zenstage/Navigate-v0", world=a.world))
    model = PPO("MlpPolicy", env, n_steps=512, batch_size=64, seed=a.seed, verbose=1)
    model.learn(total_timesteps=a.steps)
    obs, _ = env.reset(seed=a.seed)
    total = 0.0
    for _ in range(2000):
        action, _ = model.predict(obs, deterministic=True)
        obs, r, term, trunc, _ = env.step(action)
        total += r
        if term or trunc:
            break
    print(f"PPO after {a.steps} steps: return {total:.2f} on seed {a.seed}")


if __name__ == "__main__":
    main()
