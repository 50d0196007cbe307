"""Extension points: a new agent is one file plus one registration, and the benchmark CLI runs it."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import pytest

from fetch_tidy.agents.registry import AGENTS
from fetch_tidy.envs.config import FetchTidyConfig
from fetch_tidy.errors import ConfigError, UnknownNameError
from fetch_tidy.plugins import Registry

# One file: an agent that keeps the arm where it is for a number of steps (its own setting),
# through the robot interface.
STILL_AGENT = """
from fetch_tidy.agents.base import EpisodeReport
from fetch_tidy.agents.registry import AgentEntry, AgentOption
from fetch_tidy.agents.skills.robot import SimRobot


class StillAgent:
    name = "still"

    def __init__(self, hold, seed):
        self.hold, self.seed = hold, seed

    def run_episode(self, env, obs, on_step=None):
        robot = SimRobot(env, on_step)
        for _ in range(self.hold):
            robot.step(robot.joints(), 1.0)
        return EpisodeReport(steps=robot.steps, sim_time=robot.steps * robot.control_dt, gave_up="it only holds still")


ENTRY = AgentEntry(
    settings=lambda cfg: cfg.options["hold"],
    make=lambda hold, seed: StillAgent(hold, seed),
    label=lambda cfg: f"still for {cfg.options['hold']} steps",
    options=(AgentOption("hold", 1, "control steps to hold still (default 1)"),),
)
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


def _cli(plugin, args: list[str], ok: bool = True) -> subprocess.CompletedProcess[str]:
    """``fetch-tidy ARGS`` in a process that sees ``plugin``; it must exit 0 (``ok``) or 2."""
    env = {**os.environ, "PYTHONPATH": str(plugin), "MUJOCO_GL": "egl"}
    run = subprocess.run(
        [sys.executable, "-m", "fetch_tidy.cli", *args], env=env, capture_output=True, text=True, timeout=600
    )
    assert run.returncode == (0 if ok else 2), run.stderr[-3000:]
    return run


def _benchmark(plugin, out, args: list[str]) -> dict:
    """``fetch-tidy benchmark ARGS`` in a process that sees ``plugin``; its results.json."""
    _cli(plugin, ["benchmark", *args, "--out", str(out)])
    return json.loads((out / "results.json").read_text())


def test_the_built_in_agents_are_registered_and_unknown_names_are_listed():
    assert AGENTS.names()[:2] == ("oracle", "imagined")
    with pytest.raises(UnknownNameError, match="unknown agent 'psychic'; known: oracle, imagined"):
        AGENTS.get("psychic")
    reg: Registry[int] = Registry("thing")
    reg.register("one", 1)
    with pytest.raises(ConfigError, match="registered already"):
        reg.register("one", 2)


def test_a_new_agent_with_a_setting_is_one_file_plus_one_registration_and_runs_through_the_benchmark_cli(tmp_path):
    plugin = _plugin(tmp_path, "still_agent", STILL_AGENT, "fetch_tidy.agents", "still")
    args = ["--agent", "still", "--episodes", "2", "--objects", "2-3", "--object-set", "proxy", "--workers", "2"]
    results = _benchmark(plugin, tmp_path / "run", [*args, "--hold", "3"])
    assert [e["index"] for e in results["episodes"]] == [0, 1]
    assert all(not e["success"] and e["gave_up"] == "it only holds still" for e in results["episodes"])
    dt = FetchTidyConfig().control_dt
    assert all(e["sim_time_s"] == pytest.approx(3 * dt, abs=1e-3) for e in results["episodes"])  # its setting held
    assert results["settings"]["agent"] == "still" and results["settings"]["hold"] == 3
    # its flag is listed, checked, and refused for an agent that does not take it
    assert "--hold HOLD" in _cli(plugin, ["benchmark", "--help"]).stdout
    bad = _cli(plugin, ["benchmark", "--agent", "oracle", "--hold", "3", "--out", str(tmp_path / "x")], ok=False)
    assert "agent 'oracle' has no option 'hold'; its options: none" in bad.stderr
    assert "invalid int value" in _cli(plugin, ["benchmark", "--agent", "still", "--hold", "x"], ok=False).stderr


def test_agent_options_are_checked_and_take_their_defaults():
    from fetch_tidy.harness.benchmark import BenchmarkConfig

    cfg = BenchmarkConfig.of(agent="imagined", imaginer="rule", depth=False)
    assert cfg.options == {
        "imaginer": "rule",
        "estimator": "geometric",
        "reader": "geometric",
        "initial_poses": "perceived",
        "depth": False,
    }
    assert cfg.agent_config().imaginer == "rule" and cfg.label() == "imagined (rule, geometric, RGB only)"
    assert cfg.key()["imaginer"] == "rule" and "options" not in cfg.key()  # stored flat, as before
    with pytest.raises(ConfigError, match="option depth='no'; must be True or False"):
        BenchmarkConfig.of(agent="imagined", depth="no")
    with pytest.raises(ConfigError, match="option imaginer='psychic'; allowed: rule, ours"):
        BenchmarkConfig.of(agent="imagined", imaginer="psychic")
    with pytest.raises(ConfigError, match="agent 'oracle' has no option 'imaginer'"):
        BenchmarkConfig.of(agent="oracle", imaginer="rule")
    # A key stored before the agents declared their options holds the imagined agent's for every agent.
    old = {**BenchmarkConfig().key(), "imaginer": "ours", "estimator": "geometric", "depth": True}
    assert BenchmarkConfig.from_key(old).key() == BenchmarkConfig().key()


# One file: an imaginer of the library's own kind (it imports nothing but fetch_tidy.imagine): the
# learned arranger's goal, its messy-image segmentation withheld (so it counts as one that does not segment).
ECHO_IMAGINER = """
import numpy as np

from fetch_tidy.imagine.imaginer import ImaginedGoal
from fetch_tidy.imagine.imaginers import ImaginerEntry, ImaginerRequest, make_imaginer


class Echo:
    def __init__(self, request):
        self.inner = make_imaginer("ours", request)
        self.size, self.object_area, self.counter = self.inner.size, self.inner.object_area, self.inner.counter

    def imagine(self, rgb, style=None, found=None):
        goal = self.inner.imagine(rgb, style, found)
        return ImaginedGoal(np.zeros_like(goal.semantic_mask), goal.tidy_mask, goal.tidy_rgb, goal.headings)

    def can_imagine(self, style):
        return self.inner.can_imagine(style)

    def segment_rgb(self, rgb):
        return self.inner.segment_rgb(rgb)

    def close(self):
        self.inner.close()


ENTRY = ImaginerEntry(make=Echo, segments=False)
"""


def test_a_new_imaginer_in_the_library_is_one_file_plus_one_registration(tmp_path, tiny_pairs, tiny_weights):
    plugin = _plugin(tmp_path, "echo_imaginer", ECHO_IMAGINER, "fetch_tidy.imaginers", "echo")
    imports = [line.split()[1] for line in ECHO_IMAGINER.splitlines() if line.startswith("from fetch_tidy")]
    above = ("fetch_tidy.envs", "fetch_tidy.agents", "fetch_tidy.harness")  # what the library may not import
    assert imports and not [m for m in imports if m.startswith(above)]
    # fetch-tidy imagine
    png = tmp_path / "echo.png"
    out = _cli(plugin, ["imagine", "--imaginer", "echo", "--object-set", "ycb", "--out", str(png)]).stdout
    assert "imagined (echo, rows" in out and png.stat().st_size > 1000
    # fetch-tidy evaluate imagine: scored beside ours, its figures' columns from the registry
    run = tmp_path / "eval"
    args = ["evaluate", "imagine", "--data", *map(str, tiny_pairs), "--weights", str(tiny_weights)]
    _cli(plugin, [*args, "--imaginers", "ours,echo", "--latency-images", "0", "--out", str(run)])
    summary = json.loads((run / "results.json").read_text())["summary"]
    assert summary["echo"]["tidy_miou"] == summary["ours"]["tidy_miou"] and summary["echo"]["scenes"] == 4
    assert summary["echo"]["seg_miou"] is None and summary["ours"]["seg_miou"] is not None
    import cv2

    columns = {name: cv2.imread(str(run / name)).shape[1] for name in ("fig18_rgb.png", "fig19_masks.png")}
    assert columns == {"fig18_rgb.png": 4 * 48 * 2, "fig19_masks.png": 3 * 48 * 2}  # input, ours, (echo), truth
    # fetch-tidy benchmark: the imagined agent tidies with it
    args = ["--agent", "imagined", "--imaginer", "echo", "--episodes", "1", "--objects", "2-2", "--object-set", "ycb"]
    results = _benchmark(plugin, tmp_path / "run", args)
    (episode,) = results["episodes"]
    assert results["settings"]["imaginer"] == "echo"
    assert episode["goal_count_consistent"] and episode["perceived_counts_correct"]


# One file: a target reader that aims every object at the spot the geometric reader gives the first.
HUDDLE_ESTIMATOR = """
from fetch_tidy.perception.estimators import ESTIMATORS, EstimatorEntry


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

from fetch_tidy.scene.tidy import StyleEntry


def front_line(names, table, style):
    ys = np.linspace(-0.2, 0.2, len(names)) if len(names) > 1 else np.zeros(1)
    return np.array([(0.55, y, 0.0) for y in ys])


ENTRY = StyleEntry(front_line, summary="every object in one line along the front edge")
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
    code = "from fetch_tidy.imagine.arranging import ArrangingImaginer; ArrangingImaginer('ours', style='front')"
    env = {**os.environ, "PYTHONPATH": str(plugin)}
    run = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert run.returncode != 0 and "style 'front'" in run.stderr
    assert "learned rows, columns, size, in_place;" in run.stderr
    # the rule imaginer draws it, and the oracle tidies the env's goal in it
    png = tmp_path / "front.png"
    args = ["imagine", "--imaginer", "rule", "--style", "front", "--object-set", "ycb", "--n-objects", "2"]
    assert "imagined (rule, front" in _cli(plugin, [*args, "--out", str(png)]).stdout
    args = ["--agent", "oracle", "--style", "front", "--episodes", "1", "--objects", "2-2", "--object-set", "proxy"]
    results = _benchmark(plugin, tmp_path / "run", args)
    (episode,) = results["episodes"]
    assert results["settings"]["style"] == "front" and episode["success"]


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
