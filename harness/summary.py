"""The totals of a benchmark's episode records: rates with their counts and intervals, errors, times,
and the imagined agent's stages."""

from __future__ import annotations

from collections import Counter
from typing import Any

import numpy as np

from fetch_tidy.harness.records import EpisodeRecord
from fetch_tidy.stats import Rate


def summarize(episodes: list[EpisodeRecord]) -> dict[str, Any]:
    """Totals over episodes: success rates, errors, planning and episode times."""
    times = np.array([t for e in episodes for t in e.planning_times_s] or [np.nan])
    placed = [p for e in episodes for p in e.placed]
    pos = [x for e in episodes for x in e.position_error_m]
    yaw = [x for e in episodes for x in e.yaw_error_deg if x is not None]
    moves = sum(e.moves for e in episodes)
    deferred = sum(e.moves_deferred for e in episodes)
    plans = sum(e.plans for e in episodes)
    by_count: dict[str, dict[str, float]] = {}
    for n in sorted({e.n_objects for e in episodes}):
        sel = [e for e in episodes if e.n_objects == n]
        by_count[str(n)] = {
            "episodes": len(sel),
            "arrangement_success_rate": float(np.mean([e.success for e in sel])),
            "object_placement_rate": float(np.mean([p for e in sel for p in e.placed])),
            "episode_wall_time_median_s": float(np.median([e.episode_wall_time_s for e in sel])),
        }
    by_class: dict[str, Rate] = {}
    for name in sorted({o for e in episodes for o in e.objects}):
        flags = [p for e in episodes for o, p in zip(e.objects, e.placed, strict=True) if o == name]
        by_class[name] = Rate(sum(bool(f) for f in flags), len(flags))
    rates = {
        "arrangement_success": Rate(sum(bool(e.success) for e in episodes), len(episodes)),
        "object_placement": Rate(sum(bool(p) for p in placed), len(placed)),
        "tidy": Rate(sum(bool(e.tidy) for e in episodes), len(episodes)),
        "pick_success": Rate(sum(e.moves_placed for e in episodes), max(0, moves - deferred)),
    }
    judged_near = [e.tidy_near for e in episodes if e.tidy_near is not None]
    if judged_near:  # a style that reads the scene, and records that hold the carry judge's verdict
        rates["tidy_near"] = Rate(sum(judged_near), len(judged_near))
    return {
        "episodes": len(episodes),
        "objects": len(placed),
        "rates": {k: r.as_dict() for k, r in rates.items()},
        "arrangement_success_rate": float(np.mean([e.success for e in episodes])),
        "object_placement_rate": float(np.mean(placed)),
        "position_error_median_m": float(np.median(pos)),
        "yaw_error_median_deg": float(np.median(yaw)) if yaw else None,
        "pick_success_rate": sum(e.moves_placed for e in episodes) / max(1, moves - deferred),
        "moves_deferred": deferred,
        "grasp_attempts": sum(e.grasp_attempts for e in episodes),
        "grasp_retries": sum(e.grasp_retries for e in episodes),
        "planning_queries": plans,
        "planning_success_rate": sum(e.plans_succeeded for e in episodes) / max(1, plans),
        "planning_time_median_s": float(np.nanmedian(times)),
        "planning_time_p95_s": float(np.nanpercentile(times, 95)),
        "episode_wall_time_median_s": float(np.median([e.episode_wall_time_s for e in episodes])),
        "sim_time_median_s": float(np.median([e.sim_time_s for e in episodes])),
        "truncated_episodes": sum(e.truncated for e in episodes),
        "by_object_count": by_count,
        "placement_rate_by_class": {k: r.value for k, r in by_class.items()},
        "placement_by_class": {k: r.as_dict() for k, r in by_class.items()},
        "tidy_rate": float(np.mean([e.tidy for e in episodes])),
        "failure_causes": dict(Counter(e.failure_stage.value for e in episodes if e.failure_stage is not None)),
        **stage_summary(episodes),
    }


def stage_summary(episodes: list[EpisodeRecord]) -> dict[str, Any]:
    """Totals of the imagined agent's stages (empty for the oracle)."""
    staged = [e.stages for e in episodes if e.stages is not None]
    if not staged:
        return {}
    init = [x for s in staged for x in s.initial_position_error_m] or [np.nan]
    tgt = [x for s in staged for x in s.target_position_error_m] or [np.nan]
    # Records written before the heading errors were kept have none.
    turn = [x for s in staged for xs in (s.initial_yaw_error_deg or {}).values() for x in xs]
    return {
        "perception_count_rate": float(np.mean([s.perceived_counts_correct for s in staged])),
        "initial_position_error_median_m": float(np.nanmedian(init)),
        **(
            {
                "initial_yaw_error_median_deg": float(np.median(turn)),
                "initial_yaw_error_p99_deg": float(np.percentile(turn, 99)),
            }
            if turn
            else {}
        ),
        "goal_count_consistency": float(np.mean([s.goal_count_consistent for s in staged])),
        "target_position_error_median_m": float(np.nanmedian(tgt)),
        "target_position_error_p90_m": float(np.nanpercentile(tgt, 90)),
        "imagination_time_median_s": float(np.median([s.imagination_s for s in staged])),
    }
