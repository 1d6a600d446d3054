"""zenstage as a Gymnasium environment (``envs.py``) and a PettingZoo ParallelEnv (``parallel.py``).

    import gymnasium as gym
    import zenstage.client.gym  # registers zenstage/Navigate-v0

    env = gym.make("zenstage/Navigate-v0", world="worlds/s1.world", robot="r0")

Gymnasium 1.x no longer loads plugins from entry points, so this import comes first (or the id
``"zenstage.client.gym:zenstage/Navigate-v0"``, which makes Gymnasium import it).
"""

from .envs import ENV_ID, EnvError, NavigateEnv, register_envs
from .parallel import NavigateParallelEnv

__all__ = ["ENV_ID", "EnvError", "NavigateEnv", "NavigateParallelEnv", "register_envs"]
