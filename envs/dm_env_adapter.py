"""A ``dm_env.Environment`` view of FetchTidy-v0, for agents of the DeepMind ecosystem (dm-control, Acme)."""

from __future__ import annotations

from typing import Any

import dm_env
import gymnasium as gym
import numpy as np
from dm_env import specs
from gymnasium import spaces


def _spec(space: spaces.Space[Any], name: str) -> specs.Array:
    if not isinstance(space, spaces.Box):
        raise TypeError(f"{name}: only Box spaces map to dm_env specs, got {space}")
    if np.isfinite(space.low).all() and np.isfinite(space.high).all():
        return specs.BoundedArray(space.shape, space.dtype, space.low, space.high, name=name)
    return specs.Array(space.shape, space.dtype, name=name)


class DmEnvAdapter(dm_env.Environment):
    """Wraps a Gymnasium env with Dict observations and a Box action space as a ``dm_env.Environment``.

    Termination gives a final time step with discount 0, truncation (time limit,
    unstable physics) one with discount 1, as ``dm_env`` defines them.

    Args:
        env: e.g. ``gymnasium.make("FetchTidy-v0")``.
        seed: seed of the first reset; later resets continue the env's generator.
    """

    def __init__(self, env: gym.Env, seed: int | None = None) -> None:
        self.env = env
        self._seed = seed
        self._done = True
        self.last_info: dict[str, Any] = {}

    def reset(self) -> dm_env.TimeStep:
        obs, self.last_info = self.env.reset(seed=self._seed)
        self._seed = None
        self._done = False
        return dm_env.restart(obs)

    def step(self, action: np.ndarray) -> dm_env.TimeStep:
        if self._done:
            return self.reset()
        obs, reward, terminated, truncated, self.last_info = self.env.step(action)
        if terminated:
            self._done = True
            return dm_env.termination(reward, obs)
        if truncated:
            self._done = True
            return dm_env.truncation(reward, obs)
        return dm_env.transition(reward, obs)

    def observation_spec(self) -> dict[str, specs.Array]:
        return {k: _spec(s, k) for k, s in self.env.observation_space.spaces.items()}  # type: ignore[attr-defined]

    def action_spec(self) -> specs.BoundedArray:
        return _spec(self.env.action_space, "action")

    def close(self) -> None:
        self.env.close()
