"""The registration table of fetch-tidy's Gymnasium environments (string entry points only)."""

from __future__ import annotations

import gymnasium

ENVS: dict[str, dict[str, object]] = {
    "FetchTidy-v0": {"entry_point": "fetch_tidy.envs.fetch_tidy_env:make_fetch_tidy", "max_episode_steps": 1000},
}


def register_envs() -> None:
    """Register every env of :data:`ENVS` once (safe to call again)."""
    for env_id, kwargs in ENVS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, **kwargs)  # type: ignore[arg-type]
