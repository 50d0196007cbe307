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


def _plugin(tmp_path, module: str, source: str, group: str, name: str):
    """A folder holding one module and, as an installed package's pyproject would declare it, its
    registration: an entry point ``name`` of ``group``."""
    plugin = tmp_path / "plugin"
    plugin.mkdir()
    (plugin / f"{module}.py").write_text(source)
    info = plugin / f"{module}-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {module}\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(textwrap.dedent(f"[{group}]\n{name} = {module}:ENTRY\n"))
    return plugin


def _benchmark(plugin, out, args: list[str]) -> dict:
    """``fetch-tidy benchmark ARGS`` in a process that sees ``plugin``; its results.json."""
    env = {**os.environ, "PYTHONPATH": str(plugin), "MUJOCO_GL": "egl"}
    run = subprocess.run(
        [sys.executable, "-m", "fetch_tidy.cli", "benchmark", *args, "--out", str(out)],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    return json.loads((out / "results.json").read_text())


def test_the_built_in_agents_are_registered_and_unknown_names_are_listed():
    assert AGENTS.names()[:2] == ("oracle", "imagined")
    with pytest.raises(UnknownNameError, match="unknown agent 'psychic'; known: oracle, imagined"):
        AGENTS.get("psychic")
    reg: Registry[int] = Registry("thing")
    reg.register("one", 1)
    with pytest.raises(ConfigError, match="registered already"):
        reg.register("one", 2)


def test_a_new_agent_is_one_file_plus_one_registration_and_runs_through_the_benchmark_cli(tmp_path):
    plugin = _plugin(tmp_path, "still_agent", STILL_AGENT, "fetch_tidy.agents", "still")
    args = ["--agent", "still", "--episodes", "2", "--objects", "2-3", "--object-set", "proxy", "--workers", "2"]
    results = _benchmark(plugin, tmp_path / "run", args)
    assert [e["index"] for e in results["episodes"]] == [0, 1]
    assert all(not e["success"] and e["gave_up"] == "it only holds still" for e in results["episodes"])
    assert results["settings"]["agent"] == "still"


# One file: an imaginer that imagines what the rule imaginer does (its own name, its own registration).
ECHO_IMAGINER = """
from fetch_tidy.agents.imaginers import ImaginerEntry, make_imaginer

ENTRY = ImaginerEntry(make=lambda request: make_imaginer("rule", request), styles=("rows",))
"""


def test_a_new_imaginer_is_one_file_plus_one_registration_and_drives_the_agent(tmp_path):
    plugin = _plugin(tmp_path, "echo_imaginer", ECHO_IMAGINER, "fetch_tidy.imaginers", "echo")
    args = ["--agent", "imagined", "--imaginer", "echo", "--episodes", "1", "--objects", "2-2", "--object-set", "ycb"]
    (episode,) = _benchmark(plugin, tmp_path / "run", args)["episodes"]
    assert episode["goal_count_consistent"] and episode["perceived_counts_correct"]
