"""The Gym envs' old home, kept so that ``gym.make("zenstage.tools.gymenv:zenstage/Navigate-v0")``
still works; the envs are ``zenstage.client.gym``."""

from ..client.gym import register_envs

register_envs()
