"""Gymnasium environments of fetch-tidy (installed as ``fetch_tidy.envs``)."""

if __name__ != "fetch_tidy.envs":  # the folder imported by its bare name, from the repository root
    raise ImportError(
        "this folder is the package fetch_tidy.envs: import it as fetch_tidy.envs (after `pip install -e .`), "
        "not as 'envs'; a second copy would hold its own registries and classes"
    )

from fetch_tidy.envs.config import FetchTidyConfig
from fetch_tidy.envs.dm_env_adapter import DmEnvAdapter
from fetch_tidy.envs.fetch_tidy_env import FetchTidyEnv
from fetch_tidy.envs.rewards import compute_reward

__all__ = ["DmEnvAdapter", "FetchTidyConfig", "FetchTidyEnv", "compute_reward"]
