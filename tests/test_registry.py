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
from fetch_tidy.plugins import Registry

# One file: an agent that keeps the arm where it is for one step, through the robot interface.
STILL_AGENT = """
from fetch_tidy.agents.base import EpisodeReport
from fetch_tidy.agents.registry import AgentEntry
from fetch_tidy.agents.skills.robot import SimRobot


class StillAgent:
    name = "still"

    def __init__(self, seed):
        self.seed = seed

    def run_episode(self, env, obs, on_step=None):
        robot = SimRobot(env, on_step)
        robot.step(robot.joints(), 1.0)
        return EpisodeReport(steps=robot.steps, sim_time=robot.control_dt, gave_up="it only holds still")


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


# One file: a target reader that aims every object at the spot the geometric reader gives the first.
HUDDLE_ESTIMATOR = """
from fetch_tidy.agents.estimators import ESTIMATORS, EstimatorEntry


class Huddle:
    def __init__(self):
        self.inner = ESTIMATORS.get("geometric").make(None)

    def read(self, view):
        targets = self.inner.read(view)
        targets.poses[:] = targets.poses[:1]
        return targets


ENTRY = EstimatorEntry(lambda weights: Huddle())
"""


def test_a_new_estimator_is_one_file_plus_one_registration_and_runs_through_the_benchmark_cli(tmp_path):
    plugin = _plugin(tmp_path, "huddle_estimator", HUDDLE_ESTIMATOR, "fetch_tidy.estimators", "huddle")
    args = ["--agent", "imagined", "--estimator", "huddle", "--episodes", "1", "--objects", "3-3"]
    results = _benchmark(plugin, tmp_path / "run", [*args, "--object-set", "ycb"])
    (episode,) = results["episodes"]
    assert results["settings"]["estimator"] == "huddle"
    # every target is the first one's, so at most one object can end at a goal of its class
    errors = sorted(episode["target_position_error_m"])
    assert errors[0] < 0.02 and errors[-1] > 0.05 and not episode["success"]


# One file: a tidy style, every object in one line along the table's front edge.
FRONT_STYLE = """
import numpy as np


def front_line(names, table, style):
    ys = np.linspace(-0.2, 0.2, len(names)) if len(names) > 1 else np.zeros(1)
    return np.array([(0.55, y, 0.0) for y in ys])


ENTRY = front_line
"""


def _python(plugin, code: str) -> str:
    env = {**os.environ, "PYTHONPATH": str(plugin)}
    run = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr[-3000:]
    return run.stdout


def test_a_new_tidy_style_is_one_file_plus_one_registration(tmp_path):
    plugin = _plugin(tmp_path, "front_style", FRONT_STYLE, "fetch_tidy.styles", "front")
    code = textwrap.dedent("""
        from fetch_tidy.envs.config import FetchTidyConfig
        from fetch_tidy.scene.tidy import STYLES, TidyStyle, tidy_layout
        from fetch_tidy.imagine.networks.tensors import style_index
        names = ["005_tomato_soup_can", "004_sugar_box"]
        goals = tidy_layout(names, FetchTidyConfig().table, TidyStyle(arrangement="front"))
        print(STYLES.names(), goals[:, 1].round(2).tolist(), style_index("front"))
    """)
    out = _python(plugin, code)
    assert "('rows', 'columns', 'size', 'in_place', 'front') [-0.2, 0.2] 4" in out
    # the shipped networks keep the styles they learned: asking one for the new style is a clear error
    code = "from fetch_tidy.imagine.imaginer import GoalImaginer; GoalImaginer('ours', style='front')"
    env = {**os.environ, "PYTHONPATH": str(plugin)}
    run = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert run.returncode != 0 and "style 'front'" in run.stderr
    assert "learned rows, columns, size, in_place;" in run.stderr


# One file: a planner, OMPL's RRT-Connect with a shorter range.
SHORT_PLANNER = """
from ompl import geometric as og


def ENTRY(si):
    planner = og.RRTConnect(si)
    planner.setRange(0.5)
    return planner
"""


def test_a_new_planner_is_one_file_plus_one_registration(tmp_path):
    plugin = _plugin(tmp_path, "short_planner", SHORT_PLANNER, "fetch_tidy.planners", "ShortRRTConnect")
    code = textwrap.dedent("""
        import numpy as np
        from fetch_tidy.motion.planner import PLANNERS, MotionPlanner, PlannerConfig

        class Wall:  # a wall across the straight line, open at one end
            checks = 0

            def is_free(self, q, clearance=None):
                self.checks += 1
                return not (abs(q[0]) < 0.1 and q[1] < 0.6)

            def collisions(self, q):
                return [] if self.is_free(q) else [("arm", "wall", 0.0)]

            def segment_free(self, a, b, resolution):
                return all(self.is_free(a + t * (b - a)) for t in np.linspace(0, 1, 200))

        lo, hi = -np.ones(2), np.ones(2)
        start, goal = np.array([-0.5, 0.0]), np.array([0.5, 0.0])
        result = MotionPlanner(Wall(), lo, hi, PlannerConfig(planner="ShortRRTConnect"), 0).plan(start, goal)
        print(PLANNERS.names()[-1], result.success, result.attempts)
    """)
    assert "ShortRRTConnect True 1" in _python(plugin, code)
