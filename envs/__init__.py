"""Gymnasium environments of fetch-tidy (installed as ``fetch_tidy.envs``)."""

from fetch_tidy.envs.config import FetchTidyConfig
from fetch_tidy.envs.dm_env_adapter import DmEnvAdapter
from fetch_tidy.envs.fetch_tidy_env import FetchTidyEnv
from fetch_tidy.envs.rewards import compute_reward

__all__ = ["DmEnvAdapter", "FetchTidyConfig", "FetchTidyEnv", "compute_reward"]
