"""PettingZoo's ``ParallelEnv`` over zenstage: one agent per robot of a world (``envs.py`` has
the single-robot Gymnasium env whose observation, action and reward each agent has)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from gymnasium import spaces

from ...server.sim import world as world_mod
from ..ltl.route import Route
from .envs import COLLISION_PENALTY, EnvError
from .observe import blob_summary, observation_space, scale

try:  # PettingZoo is optional beside Gymnasium (both in zenstage[gym])
    from pettingzoo import ParallelEnv
except ImportError:  # pragma: no cover
    ParallelEnv = object


class NavigateParallelEnv(ParallelEnv):
    """PettingZoo's ``ParallelEnv`` for a world with several robots: one agent per robot.

    Each agent has :class:`NavigateEnv`'s observation, action and reward (its own route
    progress and collisions); the world steps once per ``step`` with every agent's action. An
    agent leaves the episode when it reaches the goal (terminated); all leave at ``quit_time``
    (truncated). In-process: the world steps here.
    """

    metadata = {"render_modes": ["rgb_array"], "name": "zenstage_navigate_v0"}

    def __init__(
        self,
        world: str | Path = "worlds/duo.world",
        collision_penalty: float = COLLISION_PENALTY,
        render_mode: str | None = None,
    ) -> None:
        path = Path(world)
        if not path.is_file():
            raise EnvError(f"{path}: no such world file")
        self.w = world_mod.load(str(path), 0)
        self.render_mode = render_mode
        self.possible_agents = list(self.w.robots)
        self.agents: list[str] = []
        self.collision_penalty = float(collision_penalty)
        try:
            self.route = Route(self.w)
        except ValueError as e:
            raise EnvError(f"{path}: the navigation reward needs a goal zone ({e})") from None
        self._spaces = {a: self._space(a) for a in self.possible_agents}
        self._act = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
        self._background = None
        self._left: dict[str, float] = {}
        self._hits: dict[str, int] = {}

    def _rangers(self, robot: str):
        return [m for m in self.w.rangers if m.name.startswith(f"{robot}.")]

    def _space(self, robot: str) -> spaces.Dict:
        return observation_space(self.w, self._rangers(robot))

    def observation_space(self, agent: str) -> spaces.Dict:
        return self._spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        return self._act

    def _obs(self, robot: str) -> dict:
        w, sp = self.w, self._spaces[robot]
        out: dict = {}
        for k, m in enumerate(self._rangers(robot)):
            box = sp[f"ranger{k}"]
            out[f"ranger{k}"] = np.clip(
                w.ranger_reading(m).ranges.astype(np.float32), box.low, box.high
            )
        bfs = [m for m in w.blobfinders if m.name.startswith(f"{robot}.")]
        out["blob"] = (
            blob_summary(w.blobs(bfs[0]), bfs[0].width, bfs[0].height)
            if bfs
            else (np.zeros(3, np.float32))
        )
        slot = w.robots[robot].slot
        x, y, a = w.drive.est[slot]
        pb = sp["pose"]
        pose = np.array([x, y, math.remainder(a, 2 * math.pi)], np.float32)
        out["pose"] = np.clip(pose, pb.low, pb.high)
        out["stall"] = int(bool(w.drive.stall[slot]))
        return out

    def reset(self, seed: int | None = None, options: dict | None = None):
        s = int(seed) if seed is not None else int(np.random.default_rng().integers(0, 2**31 - 1))
        self.w.reset(s)
        self.route = Route(self.w)
        self._background = None
        self.agents = list(self.possible_agents)
        obs = {a: self._obs(a) for a in self.agents}
        self._left = {a: self.route.remaining(*obs[a]["pose"][:2]) for a in self.agents}
        self._hits = {a: 0 for a in self.agents}
        return obs, {a: {} for a in self.agents}

    def step(self, actions: dict):
        w = self.w
        for a in self.agents:
            u = np.clip(np.asarray(actions.get(a, (0.0, 0.0)), dtype=float).reshape(2), -1, 1)
            vb = w.robots[a].velocity_bounds
            w.set_speed(a, scale(u[0], vb[0], vb[1]), 0.0, scale(u[1], vb[6], vb[7]))
        w.step()
        obs, rew, term, trunc, info = {}, {}, {}, {}, {}
        timeout = w.episode.status == "timeout"
        for a in self.agents:
            o = self._obs(a)
            left = self.route.remaining(float(o["pose"][0]), float(o["pose"][1]))
            hits = int(w.drive.collisions[w.robots[a].slot])
            prog = self._left[a] - left if math.isfinite(left + self._left[a]) else 0.0
            rew[a] = float(prog - self.collision_penalty * (hits - self._hits[a]))
            self._left[a], self._hits[a] = left, hits
            obs[a] = o
            term[a] = w.episode.status == "goal" and w.episode.robot == a
            trunc[a] = timeout
            info[a] = {"time": w.time, "route_left_m": left, "collisions": hits}
        self.agents = [a for a in self.agents if not (term[a] or trunc[a])]
        if w.episode.status == "goal":  # one robot's goal ends the world's episode for all
            for a in self.agents:
                trunc[a] = True
            self.agents = []
        return obs, rew, term, trunc, info

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from ...server import render

        if self._background is None:
            self._background = render.Background(self.w)
        return self._background.frame(self.w)

    def close(self) -> None:
        pass

    def state(self) -> np.ndarray:
        return self.w.poses.astype(np.float32).ravel()
