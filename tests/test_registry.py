"""Extension points: a new agent is one file plus one registration, and the benchmark CLI runs it."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import pytest

from fetch_tidy.agents.registry import AGENTS
from fetch_tidy.errors import ConfigError, UnknownNameError
from fetch_tidy.registry import Registry

# One file: an agent that keeps the arm where it is for one step.
STILL_AGENT = """
import numpy as np
from fetch_tidy.agents.base import EpisodeReport
from fetch_tidy.agents.registry import AgentEntry


class StillAgent:
    name = "still"

    def __init__(self, seed):
        self.seed = seed

    def run_episode(self, env, obs, on_step=None):
        core = env.unwrapped
        hold = np.append(core.data.qpos[core.scene.qpos_planning], 1.0)
        obs, _, _, truncated, info = env.step(hold)
        if on_step is not None:
            on_step(obs, info)
        return EpisodeReport(steps=1, sim_time=core.config.control_dt, gave_up="it only holds still")


ENTRY = AgentEntry(settings=lambda cfg: None, make=lambda settings, seed: StillAgent(seed), label=lambda cfg: "still")
"""


def test_the_built_in_agents_are_registered_and_unknown_names_are_listed():
    assert AGENTS.names()[:2] == ("oracle", "imagined")
    with pytest.raises(UnknownNameError, match="unknown agent 'psychic'; known: oracle, imagined"):
        AGENTS.get("psychic")
    reg: Registry[int] = Registry("thing")
    reg.register("one", 1)
    with pytest.raises(ConfigError, match="registered already"):
        reg.register("one", 2)


def test_a_new_agent_is_one_file_plus_one_registration_and_runs_through_the_benchmark_cli(tmp_path):
    plugin = tmp_path / "plugin"
    plugin.mkdir()
    (plugin / "still_agent.py").write_text(STILL_AGENT)
    info = plugin / "still_agent-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: still-agent\nVersion: 0.1\n")
    # The registration: an entry point of the group fetch_tidy.agents, as the package's pyproject would declare.
    (info / "entry_points.txt").write_text(textwrap.dedent("[fetch_tidy.agents]\nstill = still_agent:ENTRY\n"))
    env = {**os.environ, "PYTHONPATH": str(plugin), "MUJOCO_GL": "egl"}
    out = tmp_path / "run"
    args = ["benchmark", "--agent", "still", "--episodes", "2", "--objects", "2-3", "--object-set", "proxy"]
    run = subprocess.run(
        [sys.executable, "-m", "fetch_tidy.cli", *args, "--workers", "2", "--out", str(out)],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    results = json.loads((out / "results.json").read_text())
    assert [e["index"] for e in results["episodes"]] == [0, 1]
    assert all(not e["success"] and e["gave_up"] == "it only holds still" for e in results["episodes"])
    assert results["settings"]["agent"] == "still"


# One file: an imaginer that imagines what the rule imaginer does (its own name, its own registration).
ECHO_IMAGINER = """
from fetch_tidy.agents.imaginers import ImaginerEntry, make_imaginer

ENTRY = ImaginerEntry(make=lambda request: make_imaginer("rule", request), styles=("rows",))
"""


def test_a_new_imaginer_is_one_file_plus_one_registration_and_drives_the_agent(tmp_path):
    plugin = tmp_path / "plugin"
    plugin.mkdir()
    (plugin / "echo_imaginer.py").write_text(ECHO_IMAGINER)
    info = plugin / "echo_imaginer-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: echo-imaginer\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[fetch_tidy.imaginers]\necho = echo_imaginer:ENTRY\n")
    env = {**os.environ, "PYTHONPATH": str(plugin), "MUJOCO_GL": "egl"}
    out = tmp_path / "run"
    args = ["benchmark", "--agent", "imagined", "--imaginer", "echo", "--episodes", "1", "--objects", "2-2"]
    run = subprocess.run(
        [sys.executable, "-m", "fetch_tidy.cli", *args, "--object-set", "ycb", "--out", str(out)],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    (episode,) = json.loads((out / "results.json").read_text())["episodes"]
    assert episode["goal_count_consistent"] and episode["perceived_counts_correct"]
