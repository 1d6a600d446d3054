"""zenstage as a Gymnasium environment, ``zenstage/Navigate-v0`` (PettingZoo's: ``parallel.py``).

    import zenstage.client.gym  # registers the ids (Gymnasium 1.x loads no entry points)
    env = gymnasium.make("zenstage/Navigate-v0", world="worlds/s1.world")
    # or in one line: gymnasium.make("zenstage.client.gym:zenstage/Navigate-v0", ...)
    obs, info = env.reset(seed=1)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

Built on the client library, so the observations are the ones a Player controller reads:
in-process by default (the world steps in this process, no Zenoh), or ``connect=ENDPOINT`` to
drive a robot of a running ``zenstage serve`` over Zenoh, with the same observations from the
same seed and actions.

- **Observations** (a ``Dict``): ``ranger<i>`` (each ranger's readings, bounded by its range
  or its raw-value table), ``blob`` (seen, largest blob's x in [-1, 1], its area as a share of
  the image; zeros without a blobfinder), ``pose`` (x, y within the world's bounds, heading in
  [-pi, pi]) and ``stall``.
- **Actions**: ``Box([-1, -1], [1, 1])``, normalised (v, omega) mapped to the position model's
  ``velocity_bounds``. Out-of-space actions are clipped, with a warning once.
- **Reward**: progress along the shortest free-space route to the goal (the GA's route,
  ``client/ltl/route.py``; m nearer the goal this step) minus ``collision_penalty`` per collision;
  ``terminated`` at the goal, ``truncated`` at ``quit_time``.
- ``reset(seed=...)`` re-places the world from the seed (S3's ``place_random`` included);
  ``render_mode="rgb_array"`` returns the top-down picture (the static background drawn once).
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ...proxies import (
    BlobfinderProxy,
    PlayerClient,
    PlayerError,
    Position2dProxy,
    RangerProxy,
    SimulationProxy,
)
from ...server.service.inprocess import InProcessTransport
from ...server.sim import world as world_mod
from ..ltl.route import Route
from .observe import blob_summary, observation_space, scale

ENV_ID = "zenstage/Navigate-v0"
#: Chosen: the reward's default penalty per counted collision (in metres of route progress)
COLLISION_PENALTY = 0.5


class EnvError(ValueError):
    """A world or robot the environment cannot be built on: one line."""


def register_envs() -> None:
    """Register ``zenstage/Navigate-v0`` (importing ``zenstage.client.gym`` does; Gymnasium 1.x
    no longer loads plugins from entry points, so ``gymnasium.make("zenstage.client.gym:...")``
    or that import comes first)."""
    if ENV_ID not in gym.registry:
        gym.register(ENV_ID, entry_point="zenstage.client.gym.envs:NavigateEnv")


class NavigateEnv(gym.Env):
    """One robot of a world file, rewarded for getting nearer the goal along the free space."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        world: str | Path = "worlds/s1.world",
        robot: str | None = None,
        connect: str | None = None,
        collision_penalty: float = COLLISION_PENALTY,
        render_mode: str | None = None,
        timeout: float = 10.0,
    ) -> None:
        path = Path(world)
        if not path.is_file():
            raise EnvError(f"{path}: no such world file")
        if render_mode not in (None, "rgb_array"):
            raise EnvError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self.world_path = str(path)
        self.local = world_mod.load(self.world_path, 0)  # bounds, the route, the picture
        if robot is None:
            robot = next(iter(self.local.robots), None)
        if robot not in self.local.robots:
            known = ", ".join(self.local.robots) or "none"
            raise EnvError(f"{path}: no robot {robot!r} (robots: {known})")
        self.robot = robot
        try:
            self.route = Route(self.local)
        except ValueError as e:
            raise EnvError(f"{path}: the navigation reward needs a goal zone ({e})") from None
        self.collision_penalty = float(collision_penalty)
        self.connect = connect
        if connect is None:
            self.client = PlayerClient(transport=InProcessTransport(self.local), robot=robot)
        else:
            try:
                self.client = PlayerClient(connect=connect, robot=robot, timeout=timeout)
            except PlayerError as e:
                raise EnvError(e.GetErrorStr()) from None
        c = self.client
        self.position = Position2dProxy(c, 0)
        self.sim = SimulationProxy(c)
        have = {(d.interface, d.index) for d in c.GetDeviceList()}
        self.rangers = [RangerProxy(c, i) for iface, i in sorted(have) if iface == "ranger"]
        self.blobfinder = BlobfinderProxy(c, 0) if ("blobfinder", 0) in have else None
        m = self.local.robots[robot]
        vb = m.velocity_bounds
        self._v = (float(vb[0]), float(vb[1]))
        self._w = (float(vb[6]), float(vb[7]))
        self.action_space = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
        self.observation_space = self._obs_space()
        self._warned = False
        self._background = None
        self._last_left = 0.0
        self._collisions = 0

    @property
    def velocity_bounds(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """What actions -1 and 1 map to: (v min, v max) in m/s, (omega min, omega max) in rad/s
        (the position model's ``velocity_bounds``)."""
        return self._v, self._w

    # -- spaces -----------------------------------------------------------------------------
    def _obs_space(self) -> spaces.Dict:
        for rp in self.rangers:
            rp.RequestGeom()
            rp.RequestConfigure()
        models = [self.local.by_name[f"{self.robot}.ranger:{k}"] for k in range(len(self.rangers))]
        return observation_space(self.local, models)

    # -- gymnasium API ----------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        s = int(seed) if seed is not None else int(self.np_random.integers(0, 2**31 - 1))
        self.sim.Reset(s)
        if self.connect is not None:
            self.local.reset(s)  # the same layout here, for the route and the picture
        self.route = Route(self.local)
        self._background = None
        self.client.Read()
        obs = self._obs()
        x, y = float(obs["pose"][0]), float(obs["pose"][1])
        self._last_left = self.route.remaining(x, y)
        self._collisions = self._episode_collisions()
        return obs, self._info()

    def step(self, action):
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (2,) or not np.all(np.isfinite(a)):
            raise ValueError(f"an action is two finite numbers (v, omega), got {action!r}")
        clipped = np.clip(a, -1.0, 1.0)
        if not np.array_equal(clipped, a) and not self._warned:
            warnings.warn(
                f"zenstage: action {a.tolist()} outside [-1, 1]^2, clipped (warned once)",
                stacklevel=2,
            )
            self._warned = True
        v = scale(clipped[0], *self._v)
        w = scale(clipped[1], *self._w)
        self.position.SetSpeed(v, w)
        self.client.Read()
        obs = self._obs()
        left = self.route.remaining(float(obs["pose"][0]), float(obs["pose"][1]))
        hits = self._episode_collisions()
        progress = (self._last_left - left) if math.isfinite(left + self._last_left) else 0.0
        reward = progress - self.collision_penalty * (hits - self._collisions)
        self._last_left, self._collisions = left, hits
        status = self.client.episode.get("status")
        return obs, float(reward), status == "goal", status == "timeout", self._info()

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from ...server import render

        if self.connect is not None:  # draw the robot where the server says it is
            self.local.set_pose(self.robot, *self.sim.GetPose2d(self.robot))
        if self._background is None:
            self._background = render.Background(self.local)
        return self._background.frame(self.local)

    def close(self) -> None:
        self.client.close()

    # -- helpers ----------------------------------------------------------------------------
    def _obs(self) -> dict:
        out: dict = {}
        for k, rp in enumerate(self.rangers):
            box = self.observation_space[f"ranger{k}"]
            r = np.asarray(rp.GetRanges(), dtype=np.float32)
            out[f"ranger{k}"] = np.clip(r, box.low, box.high).astype(np.float32)
        out["blob"] = self._blob()
        p = self.position
        a = math.remainder(p.GetYaw(), 2 * math.pi)
        pb = self.observation_space["pose"]
        out["pose"] = np.clip(np.array([p.GetXPos(), p.GetYPos(), a], np.float32), pb.low, pb.high)
        out["stall"] = int(bool(p.GetStall()))
        return out

    def _blob(self) -> np.ndarray:
        bf = self.blobfinder
        if bf is None:
            return np.zeros(3, np.float32)
        blobs = [bf.GetBlob(k) for k in range(bf.GetCount())]
        return blob_summary(blobs, bf.GetWidth(), bf.GetHeight())

    def _episode_collisions(self) -> int:
        return int(self.client.episode.get("collisions", {}).get(self.robot, 0))

    def _info(self) -> dict:
        return {
            "time": self.client.time,
            "route_left_m": self._last_left,
            "collisions": self._collisions,
            "episode": self.client.episode.get("status"),
        }


register_envs()
