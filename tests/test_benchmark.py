"""The arrangement benchmark: results files, resuming, and parallel runs identical to serial ones."""

from __future__ import annotations

import json

import pytest

from fetch_tidy.cli import main
from fetch_tidy.errors import ConfigError, ObjectSetError, UnknownNameError
from fetch_tidy.harness.benchmark import BenchmarkConfig, run_benchmark
from fetch_tidy.harness.records import TIMING_FIELDS


def _strip(records):
    return [{k: v for k, v in r.items() if k not in TIMING_FIELDS} for r in records]


@pytest.mark.slow
@pytest.mark.ci_subset
def test_parallel_run_matches_serial_and_resumes(tmp_path):
    cfg = BenchmarkConfig(episodes=3, seed=5, objects=(2, 3), object_set="proxy", workers=1)
    serial = run_benchmark(cfg, tmp_path / "serial", progress=False)
    parallel = run_benchmark(BenchmarkConfig(**{**cfg.__dict__, "workers": 2}), tmp_path / "par", progress=False)
    assert _strip(serial["episodes"]) == _strip(parallel["episodes"])
    s = serial["summary"]
    for key in (
        "arrangement_success_rate",
        "object_placement_rate",
        "planning_time_median_s",
        "planning_time_p95_s",
        "episode_wall_time_median_s",
    ):
        assert key in s
    out = tmp_path / "serial"
    assert (out / "results.md").read_text().startswith("Agent `oracle`")
    assert (out / "success_vs_objects.png").stat().st_size > 1000 and (out / "time_breakdown.png").exists()
    # A rerun finds every episode done and recomputes the same summary without running any.
    (out / "episodes" / "ep0001.json").unlink()
    again = run_benchmark(cfg, out, progress=False)
    assert _strip(again["episodes"]) == _strip(serial["episodes"])
    assert json.loads((out / "results.json").read_text())["summary"]["episodes"] == 3


def test_resuming_with_other_settings_is_refused(tmp_path):
    (tmp_path / "settings.json").write_text(json.dumps({"agent": "oracle", "seed": 99}))
    with pytest.raises(ConfigError, match="other settings"):
        run_benchmark(BenchmarkConfig(episodes=1, object_set="proxy"), tmp_path, progress=False)


@pytest.mark.parametrize(
    "args, message",
    [
        (["--objects", "9-4"], "MIN-MAX"),
        (["--agent", "psychic"], "invalid choice"),
        (["--episodes", "0"], "whole number"),
        (["--grasp", "glue"], "invalid choice"),
    ],
)
def test_cli_rejects_bad_arguments(args, message, capsys):
    with pytest.raises(SystemExit):
        main(["benchmark", *args])
    assert message in capsys.readouterr().err


def test_cli_tidy_runs_one_episode_and_reports(capsys):
    code = main(["tidy", "--object-set", "proxy", "--seed", "2", "--n-objects", "2", "--no-video"])
    out = capsys.readouterr().out
    assert "objects placed" in out
    assert code == (0 if out.splitlines()[1].startswith("tidy") else 1)


def test_cli_tidy_says_what_the_carry_judge_found_in_a_style_that_reads_the_scene(capsys):
    args = ["tidy", "--object-set", "proxy", "--seed", "2", "--n-objects", "3", "--no-video"]
    main([*args, "--style", "in_place"])
    assert "carry judge (in_place): " in capsys.readouterr().out
    main(args)
    assert "carry judge" not in capsys.readouterr().out


def test_cli_tidy_passes_the_imaginer_and_style_to_the_agent(capsys):
    # The shipped ablation (no structural loss) never learned in_place: the agent made with it says so.
    assert main(["tidy", "--agent", "imagined", "--imaginer", "no_latent", "--style", "in_place", "--no-video"]) == 2
    err = capsys.readouterr().err
    assert "style 'in_place'" in err and "learned rows, columns, size;" in err and "--imaginer rule" in err
    with pytest.raises(SystemExit):
        main(["tidy", "--imaginer", "psychic"])
    assert "invalid choice" in capsys.readouterr().err


def test_bad_benchmark_settings_fail_before_any_episode(tmp_path):
    with pytest.raises(UnknownNameError, match="known objects"):
        BenchmarkConfig(object_names=("bogus",))
    with pytest.raises(ConfigError, match="allowed: 0 to 4"):
        BenchmarkConfig(episodes=5, video_episodes=(7,))
    with pytest.raises(ObjectSetError, match="does not exist"):
        run_benchmark(BenchmarkConfig(object_set="ycb", ycb_dir=str(tmp_path / "none")), tmp_path / "out")


def test_each_move_is_logged_with_its_situation_and_tries():
    from fetch_tidy.harness.benchmark import run_one

    record = run_one(BenchmarkConfig(episodes=1, seed=5, objects=(3, 3), object_set="proxy"), 0, None).to_json()
    log = record["move_log"]
    assert len(log) == record["moves"] > 0
    assert sum(len(m["tries"]) for m in log) == record["grasp_attempts"]
    for m in log:
        assert m["object"] in record["objects"]
        x, y, _, tilt = m["start"]
        assert 0.3 < x < 1.2 and abs(y) < 0.8 and tilt < 10  # an upright object on the table in front
        assert m["nearest_m"] > 0
        assert all(t["closed_at_step"] > 0 and t["outcome"] in ("placed", "retry", "fatal") for t in m["tries"])
        assert all(isinstance(n, int) and n > 0 for n in m["refused"].values())
    assert [m["placed"] for m in log].count(False) == len(record["move_failures"])
    # rows is judged by its canonical goal alone; the carry is recorded for every style.
    assert record["tidy_near"] is None and record["carry_m"] > 0 and record["canonical_carry_m"] > 0


def test_an_in_place_episode_is_also_judged_by_its_carry():
    from fetch_tidy.harness.benchmark import run_one
    from fetch_tidy.harness.summary import summarize

    cfg = BenchmarkConfig(episodes=1, seed=5, objects=(3, 3), object_set="proxy", style="in_place")
    typed = run_one(cfg, 0, None)
    record = typed.to_json()
    assert isinstance(record["tidy_near"], bool)
    assert record["tidy_near"] == (not record["not_near_reasons"])
    if record["success"]:  # at the canonical goal: carried about as far as it
        assert abs(record["carry_m"] - record["canonical_carry_m"]) <= 0.03 * 3
    rate = summarize([typed])["rates"]["tidy_near"]
    assert (rate["successes"], rate["n"]) == (int(record["tidy_near"]), 1)
