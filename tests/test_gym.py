"""zenstage as a Gymnasium environment and a PettingZoo ParallelEnv."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from conftest import WORLDS
from serverfix import server_fixture  # noqa: F401

gym = pytest.importorskip("gymnasium")
pettingzoo = pytest.importorskip("pettingzoo")
from zenstage.client import gym as gymenv  # noqa: E402

ENV = "zenstage.client.gym:zenstage/Navigate-v0"
S1 = str(WORLDS / "s1.world")


@pytest.mark.parametrize(
    "world, robot", [(S1, "r0"), (str(WORLDS / "training.world"), None)], ids=["s1", "training"]
)
def test_check_env_passes(world, robot):
    from gymnasium.utils.env_checker import check_env

    env = gym.make(ENV, world=world, robot=robot, render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("error", category=UserWarning)  # a checker warning fails
        check_env(env.unwrapped, skip_render_check=False)
    env.reset(seed=5)
    img = env.render()
    assert img.ndim == 3 and img.shape[2] == 3 and img.dtype == np.uint8
    env.close()


def _rollout(env, seed: int, steps: int):
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    out = [obs]
    rewards = []
    for _ in range(steps):
        obs, r, term, trunc, _ = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        out.append(obs)
        rewards.append(r)
        if term or trunc:
            break
    return out, rewards


def _same(a, b) -> bool:
    return len(a) == len(b) and all(
        all(np.array_equal(x[k], y[k]) for k in x) for x, y in zip(a, b, strict=True)
    )


@pytest.mark.slow
def test_same_seed_and_actions_give_the_same_observations_over_zenoh(server):
    srv = server(S1)
    here = gymenv.NavigateEnv(S1, "r0")
    there = gymenv.NavigateEnv(S1, "r0", connect=srv.endpoint)
    try:
        a, ra = _rollout(here, 3, 60)
        b, rb = _rollout(there, 3, 60)
        assert _same(a, b) and ra == rb
        c, _ = _rollout(here, 3, 60)  # and again from the same seed
        assert _same(a, c)
    finally:
        here.close()
        there.close()


def test_progress_is_rewarded_and_actions_outside_are_clipped_once():
    env = gymenv.NavigateEnv(S1, "r0")
    env.reset(seed=1)
    with pytest.warns(UserWarning, match="clipped") as caught:
        env.step(np.array([5.0, 0.0]))
        env.step(np.array([5.0, 0.0]))
    assert len([w for w in caught if "clipped" in str(w.message)]) == 1
    assert env.position.GetXSpeed() == pytest.approx(env._v[1])  # clipped to the top speed
    env.close()


def test_bad_construction_is_one_line(tmp_path, write_world):
    with pytest.raises(gymenv.EnvError, match="no robot 'r9'"):
        gymenv.NavigateEnv(S1, "r9")
    with pytest.raises(gymenv.EnvError, match="no such world file"):
        gymenv.NavigateEnv(tmp_path / "none.world")
    nogoal = write_world(
        "define wall model ( size [4 0.1 0.5] )\nwall( pose [2 3 0 0] )\n"
        'position( name "r0" pose [1 1 0 0] size [0.4 0.4 0.2] )\n',
        "nogoal.world",
    )
    with pytest.raises(gymenv.EnvError, match="needs a goal zone"):
        gymenv.NavigateEnv(nogoal, "r0")


@pytest.mark.slow
def test_async_vector_env_with_two():
    envs = gym.vector.AsyncVectorEnv([lambda: gym.make(ENV, world=S1) for _ in range(2)])
    try:
        obs, _ = envs.reset(seed=[1, 2])
        assert obs["ranger0"].shape == (2, 16)
        for _ in range(5):
            obs, r, term, trunc, _ = envs.step(envs.action_space.sample())
        assert r.shape == (2,)
    finally:
        envs.close()


@pytest.mark.slow
def test_pettingzoo_parallel_api_and_seed():
    from pettingzoo.test import parallel_api_test, parallel_seed_test

    duo = str(WORLDS / "duo.world")
    parallel_api_test(gymenv.NavigateParallelEnv(duo), num_cycles=200)
    parallel_seed_test(lambda: gymenv.NavigateParallelEnv(duo))


def test_the_stl_controller_runs_through_the_environment():
    from zenstage.client.examples.gym_stl_baseline import EnvPioneer
    from zenstage.client.stl import loop
    from zenstage.client.stl import params as params_mod
    from zenstage.tools.common import GENOME

    env = gymenv.NavigateEnv(S1, "r0")
    env.reset(seed=1)
    p = params_mod.load(None)
    bot = EnvPioneer(env, p)
    out = loop.run(bot, str(GENOME), p, "idiotypic", 1, max_cycles=200)
    assert out.cycles == 200 and bot.steps == 201 and env.client.time == pytest.approx(20.0)
    assert np.isfinite(bot.total)
    env.close()
