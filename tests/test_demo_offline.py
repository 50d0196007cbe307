"""The README's main job as a new user runs it: no YCB folder, no download, an empty cache."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from fetch_tidy.video import read_mp4_frames


@pytest.mark.slow
@pytest.mark.ci_subset
def test_the_demo_runs_on_the_shipped_objects_with_nothing_downloaded(tmp_path):
    env = {k: v for k, v in os.environ.items() if not k.startswith("FETCH_TIDY_")}
    env.update(MUJOCO_GL="egl", FETCH_TIDY_CACHE=str(tmp_path / "cache"), HOME=str(tmp_path))
    out = tmp_path / "demo.mp4"
    run = subprocess.run(
        [sys.executable, "-m", "fetch_tidy.cli", "demo", "--seed", "1", "--n-objects", "2", "--out", str(out)],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert "Traceback" not in run.stderr, run.stderr[-3000:]
    assert "object set: ycb (the compact copy shipped in the package" in run.stdout, run.stdout
    assert "imagined goal (ours): holds the table's objects" in run.stdout, run.stdout
    assert run.returncode == 0, run.stdout + run.stderr[-2000:]
    assert "tidy (the env's goal): 2 of 2 placed" in run.stdout
    assert read_mp4_frames(out) > 50
    assert not (tmp_path / "cache" / "ycb").exists()  # nothing was downloaded
