"""The evaluation protocol: named seed suites that never overlap, and rates with Wilson intervals."""

from __future__ import annotations

import pytest

from fetch_tidy.errors import ConfigError
from fetch_tidy.harness.benchmark import BenchmarkConfig
from fetch_tidy.harness.records import EpisodeRecord
from fetch_tidy.harness.suites import MAX_EPISODES, SUITES, suite
from fetch_tidy.harness.summary import summarize
from fetch_tidy.stats import Rate, wilson


def test_dev_and_test_seeds_never_overlap():
    dev, test = set(SUITES["dev"].seeds(MAX_EPISODES)), set(SUITES["test"].seeds(MAX_EPISODES))
    assert len(dev) == len(test) == MAX_EPISODES and not dev & test
    # the seeds the motion stack was developed and debugged on are dev seeds
    assert set(range(50)) <= dev and 7000 not in test and 42000 not in test


def test_a_suite_sets_the_seed_and_bounds_the_episodes():
    cfg = BenchmarkConfig(suite="test", episodes=3, object_set="proxy")
    assert cfg.seed == SUITES["test"].base_seed
    assert [cfg.episode_seed(i) for i in range(3)] == list(SUITES["test"].seeds(3))
    assert cfg.key()["suite"] == "test"
    with pytest.raises(ConfigError, match="sets the seed"):
        BenchmarkConfig(suite="dev", seed=7, object_set="proxy")
    with pytest.raises(ConfigError, match="at most 1000"):
        BenchmarkConfig(suite="dev", episodes=1001, object_set="proxy")
    with pytest.raises(ConfigError, match="suite='holdout'; allowed: dev, test"):
        suite("holdout")


def test_wilson_interval_matches_known_values():
    # Reference values of the Wilson score interval (z = 1.96).
    assert wilson(10, 10) == pytest.approx((0.7225, 1.0), abs=1e-4)
    assert wilson(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    assert wilson(196, 200) == pytest.approx((0.9497, 0.9922), abs=1e-4)  # worked by hand
    assert wilson(0, 0) == (0.0, 1.0)
    with pytest.raises(ValueError, match="need 0 <= successes <= n"):
        wilson(11, 10)
    assert str(Rate(196, 200)) == "98 % (196/200; 95 % CI 95-99 %)"


def _episode(success: bool, placed: list[bool]) -> EpisodeRecord:
    move = {
        "object": "004_sugar_box",
        "slot": 0,
        "start": [0.5, 0.0, 0.0, 0.0],
        "target": [0.6, 0.0, 0.0],
        "to_buffer": False,
        "nearest_m": None,
        "blocked_by": [],
        "refused": {},
        "tries": [],
        "plans": 1,
        "plans_failed": 0,
        "other_goals": 0,
    }
    return EpisodeRecord.from_json(
        {
            "success": success,
            "tidy": success,
            "placed": placed,
            "objects": ["004_sugar_box"] * len(placed),
            "n_objects": len(placed),
            "planning_times_s": [0.01],
            "position_error_m": [0.0] * len(placed),
            "yaw_error_deg": [None] * len(placed),
            "moves": len(placed),
            "moves_placed": sum(placed),
            "moves_deferred": 0,
            "grasp_attempts": len(placed),
            "grasp_retries": 0,
            "plans": 1,
            "plans_succeeded": 1,
            "episode_wall_time_s": 1.0,
            "sim_time_s": 1.0,
            "truncated": False,
            "failure_cause": "" if success else "placement: off its goal",
            "index": 0,
            "seed": 0,
            "untidy_reasons": [],
            "placement_rate": sum(placed) / len(placed),
            "upright": [True] * len(placed),
            "on_table": [True] * len(placed),
            "overlaps": [],
            "move_log": [{**move, "placed": p, "reason": "" if p else "slipped"} for p in placed],
            "plans_escalated": 0,
            "planning_wall_time_s": 0.01,
            "planning_wall_clock_nets": 0,
            "step_wall_time_s": 0.5,
            "gave_up": "",
        }
    )


def test_the_summary_gives_every_rate_with_its_count_and_interval():
    s = summarize([_episode(True, [True, True]), _episode(False, [True, False]), _episode(True, [True])])
    rates = s["rates"]
    assert rates["arrangement_success"]["successes"] == 2 and rates["arrangement_success"]["n"] == 3
    assert rates["object_placement"]["successes"] == 4 and rates["object_placement"]["n"] == 5
    lo, hi = rates["arrangement_success"]["ci95"]
    assert (lo, hi) == pytest.approx(wilson(2, 3), abs=1e-4) and lo < 2 / 3 < hi
    by_class = s["placement_by_class"]["004_sugar_box"]
    assert (by_class["successes"], by_class["n"]) == (4, 5)
