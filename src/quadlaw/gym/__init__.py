"""Gymnasium environments on the quadlaw simulator (``docs/gym.md``).

Importing this package registers ``quadlaw/Hover-v0`` and ``quadlaw/Track-v0``::

    import gymnasium, quadlaw.gym
    env = gymnasium.make("quadlaw/Track-v0", reference="figure-eight")
    envs = quadlaw.gym.QuadlawVectorEnv(1024, task="hover")     # one compiled call per step
"""

from __future__ import annotations

import gymnasium

from .core import ACTIONS, OBS_SIZE, REWARD_WEIGHTS
from .envs import HoverEnv, QuadlawVectorEnv, TrackEnv

__all__ = ["ACTIONS", "OBS_SIZE", "REWARD_WEIGHTS", "HoverEnv", "QuadlawVectorEnv", "TrackEnv"]


def _hover_vector(num_envs: int, **keywords):
    return QuadlawVectorEnv(num_envs, task="hover", **keywords)


def _track_vector(num_envs: int, **keywords):
    return QuadlawVectorEnv(num_envs, task="track", **keywords)


def _register() -> None:
    for env_id, entry, vector in (
        ("quadlaw/Hover-v0", "quadlaw.gym.envs:HoverEnv", "quadlaw.gym:_hover_vector"),
        ("quadlaw/Track-v0", "quadlaw.gym.envs:TrackEnv", "quadlaw.gym:_track_vector"),
    ):
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=entry, vector_entry_point=vector)


_register()
