"""Goal-conditioned reward of FetchTidy: a pure, vectorised function of achieved and desired goals.

:func:`compute_reward` is what an RL library calls on relabelled batches: its goals are checked
where they enter (numbers, finite, matching shapes of whole ``(x, y, z)`` triples; the env's own
also its slot count), so that a NaN never reads as "within the threshold" and a success.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from fetch_tidy.errors import InvalidGoalError


def goal_distances(achieved_goal: npt.ArrayLike, desired_goal: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Per-object distances (..., n_slots) between goal vectors of shape (..., 3 * n_slots).

    Padding slots hold zeros in both vectors, so their distance is 0.
    """
    a = np.asarray(achieved_goal, dtype=np.float64)
    d = np.asarray(desired_goal, dtype=np.float64)
    if a.shape != d.shape or a.shape[-1] % 3:
        raise ValueError(f"goal shapes {a.shape} and {d.shape} must match and end in a multiple of 3")
    diff = (a - d).reshape(*a.shape[:-1], a.shape[-1] // 3, 3)
    # What np.linalg.norm(diff, axis=-1) computes, without its Python wrapper (a step's hot path).
    return np.sqrt(np.add.reduce(diff * diff, axis=-1))


def compute_reward(
    achieved_goal: npt.ArrayLike,
    desired_goal: npt.ArrayLike,
    threshold: float,
    reward_type: str,
    n_slots: int | None = None,
) -> npt.NDArray[np.float64]:
    """Reward (...,): sparse is 0 when every object is within ``threshold`` of its goal and -1 otherwise;
    dense is minus the sum of the object distances (metres).

    Raises:
        InvalidGoalError: a goal is not numbers, holds NaN or infinity, the two differ in shape, or
            their last axis is not whole ``(x, y, z)`` triples (``n_slots`` of them, when given).
    """
    a = check_goal("achieved_goal", achieved_goal, n_slots)
    d = check_goal("desired_goal", desired_goal, n_slots)
    if a.shape != d.shape:
        raise InvalidGoalError(f"achieved_goal has shape {a.shape} and desired_goal {d.shape}; they must match")
    return reward_from_distances(goal_distances(a, d), threshold, reward_type)


def check_goal(label: str, goal: Any, n_slots: int | None = None) -> npt.NDArray[np.float64]:
    """``goal`` as a float array (..., 3 * slots), or an :class:`InvalidGoalError` naming ``label``."""
    try:
        g = np.asarray(goal, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidGoalError(f"{label}={goal!r:.80}: must be numbers, (..., 3 * slots) x, y, z per object") from None
    want = "3 * slots" if n_slots is None else f"{3 * n_slots} ({n_slots} slots x 3)"
    if g.ndim < 1 or g.shape[-1] == 0 or g.shape[-1] % 3 or (n_slots is not None and g.shape[-1] != 3 * n_slots):
        raise InvalidGoalError(f"{label} has shape {g.shape}; its last axis must be {want} values")
    bad = ~np.isfinite(g)
    if bad.any():
        where = tuple(int(i) for i in np.argwhere(bad)[0])
        raise InvalidGoalError(
            f"{label} holds {g[where]} at index {where}; goals must be finite (a NaN is no object at its goal)"
        )
    return g


def reward_from_distances(dist: npt.NDArray[np.float64], threshold: float, reward_type: str) -> npt.NDArray[np.float64]:
    """The reward of :func:`compute_reward` from per-object distances (..., n_slots)."""
    if reward_type == "sparse":
        return np.where((dist > threshold).any(axis=-1), -1.0, 0.0)
    return np.asarray(-dist.sum(axis=-1), dtype=np.float64)
