"""The imagined-goal agent tidies a real-mesh table end to end, without reading the goal or the
objects' state from the simulator."""

from __future__ import annotations

import sys
from types import SimpleNamespace
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from fetch_tidy.agents.imagined import ImaginedConfig, ImaginedGoalAgent, best_fits
from fetch_tidy.agents.skills.belief import Eyes
from fetch_tidy.agents.skills.pick_place_config import PickPlaceConfig
from fetch_tidy.agents.skills.tidy_loop import LoopConfig
from fetch_tidy.errors import ConfigError
from fetch_tidy.judges.arrangement import judge_arrangement
from fetch_tidy.perception.geometric import ObjectEstimate
from fetch_tidy.scene.catalog import OBJECT_NAMES, SEG_FIRST_OBJECT

#: What the env knows that a robot does not: the episode's objects, their poses, and the goal.
SECRETS = ("object_poses", "goal_poses", "object_names", "_desired", "_success", "_pose_idx", "_object_classes")


class Blind(gym.Wrapper):
    """Steps return no observation and no info: no goal, no object state, no success flags."""

    def step(self, action: Any) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        _, _, terminated, truncated, _ = self.env.step(action)
        return {}, 0.0, terminated, truncated, {}


def _seal(core: Any) -> None:
    """Make every secret of ``core`` (and sim segmentation renders) raise when read from outside
    the env's own module; the env itself keeps working."""

    def inside() -> bool:
        return sys._getframe(2).f_globals.get("__name__", "").startswith("fetch_tidy.envs")

    def guarded(name: str) -> property:
        def get(self: Any) -> Any:
            if not inside():
                raise AssertionError(f"the agent read the simulator's {name}")
            value = self.__dict__.get("sealed:" + name)
            return getattr(super(sealed, self), name) if value is None else value

        def put(self: Any, value: Any) -> None:
            self.__dict__["sealed:" + name] = value

        return property(get, put)

    base = type(core)
    attrs: dict[str, Any] = {}
    for name in SECRETS:
        if name in core.__dict__:
            core.__dict__["sealed:" + name] = core.__dict__.pop(name)
        attrs[name] = guarded(name)

    def render_images(self: Any, camera: str, width: int, height: int, modalities: tuple[str, ...] = ("rgb",)) -> Any:
        if "segmentation" in modalities and not sys._getframe(1).f_globals.get("__name__", "").startswith(
            "fetch_tidy.envs"
        ):
            raise AssertionError("the agent asked the simulator for a segmentation")
        return base.render_images(self, camera, width, height, modalities)

    attrs["render_images"] = render_images
    sealed = type("Sealed" + base.__name__, (base,), attrs)
    core.__class__ = sealed


@pytest.fixture(scope="module")
def episode(ycb_dir):
    env = gym.make("FetchTidy-v0", object_set="ycb", ycb_dir=str(ycb_dir), control="joint", max_episode_steps=6000)
    env.reset(seed=3, options={"objects": ["003_cracker_box", "005_tomato_soup_can", "009_gelatin_box"]})
    core = env.unwrapped
    names, goals = list(core.object_names), core.goal_poses.copy()
    _seal(core)
    agent = ImaginedGoalAgent(seed=3)
    try:
        report = agent.run_episode(Blind(env), {})
    finally:
        agent.close()
    core.__class__ = type(core).__mro__[1]  # unsealed, for the judge
    for name in SECRETS:
        if "sealed:" + name in core.__dict__:
            core.__dict__[name] = core.__dict__.pop("sealed:" + name)
    yield core, names, goals, report, agent
    env.close()


def test_the_agent_tidies_a_real_table_without_the_goal_or_the_object_state(episode):
    core, names, goals, report, _ = episode
    verdict = judge_arrangement(names, core.object_poses(), goals, core.config.table)
    assert verdict.success, [(m.name, m.reason) for m in report.moves if not m.placed]
    assert sorted(report.perception.perceived_objects) == sorted(names)
    assert report.perception.goal_count_consistent


def test_its_targets_come_from_the_imagined_image_and_are_near_the_canonical_goal(episode):
    _, names, goals, _, agent = episode
    im = agent.last
    # the goal is read at the agent's goal size, larger than the camera image (the learned imaginer
    # resizes its class scores to it)
    assert im is not None and im.tidy_mask.shape == agent.config.goal_size[::-1] != im.rgb.shape[:2]
    for name, target in zip(im.names, im.goals, strict=True):
        same = [g for n, g in zip(names, goals, strict=True) if n == name]
        assert min(np.linalg.norm(np.asarray(g[:2]) - target[:2]) for g in same) < 0.02


def test_the_seal_catches_a_peek(ycb_dir):
    env = gym.make("FetchTidy-v0", object_set="proxy", control="joint")
    env.reset(seed=0)
    core = env.unwrapped
    _seal(core)
    env.step(env.action_space.sample())  # the env itself still reads its secrets
    for name in ("object_poses", "goal_poses", "object_names"):
        with pytest.raises(AssertionError, match="read the simulator"):
            getattr(core, name)
    with pytest.raises(AssertionError, match="segmentation"):
        core.render_images("top", 32, 24, ("segmentation",))
    env.close()


def test_bad_settings_are_refused():
    with pytest.raises(ConfigError, match="imaginer"):
        ImaginedConfig(imaginer="dream")
    with pytest.raises(ConfigError, match="attach"):
        ImaginedConfig(loop=LoopConfig(skill=PickPlaceConfig(grasp="attach")))
    with pytest.raises(ConfigError, match="initial_poses"):
        ImaginedConfig(initial_poses="oracle")
    with pytest.raises(ConfigError, match="goal_size"):
        ImaginedConfig(goal_size=(0, 96))


def test_the_goal_is_imagined_for_the_objects_the_reading_confirms():
    """A blob the counter takes for one more object than the reading (with depth) found is not
    imagined (it would take a place in the goal and shift its neighbours'); an object the reading
    found and the counter missed is; both are recorded."""
    sugar, tuna = (
        SEG_FIRST_OBJECT + OBJECT_NAMES.index("004_sugar_box"),
        SEG_FIRST_OBJECT + OBJECT_NAMES.index("007_tuna_fish_can"),
    )

    class Cam:  # a camera looking straight down: 100 px a metre
        def project(self, points):
            return np.asarray(points)[:, :2] * 100

    counted = [(sugar, 60.0, 40.0), (sugar, 62.0, 45.0)]  # one sugar box seen as two
    imaginer = SimpleNamespace(counter=SimpleNamespace(centres=lambda seg: [counted]))
    table = SimpleNamespace(table=SimpleNamespace(height=0.4))
    eyes = Eyes(robot=None, camera="top", size=(128, 96), depth_size=None, cam=Cam(), reader=table)
    names, initial = ["004_sugar_box", "007_tuna_fish_can"], np.array([[0.6, 0.44, 0.0], [0.3, 0.2, 1.0]])
    found, fixes = ImaginedGoalAgent._objects_to_imagine(imaginer, eyes, np.zeros((96, 128)), names, initial)
    assert found == [(sugar, 62.0, 45.0), (tuna, 30.0, 20.0)]
    assert fixes == [
        "dropped 1 004_sugar_box the reading did not confirm",
        "added 1 007_tuna_fish_can the counter missed",
    ]


def test_more_objects_read_than_the_table_holds_drop_the_worst_fits():
    """Nine objects read for a table of eight: the one whose silhouette fits its blob worst goes
    (here a second tomato soup can, a blob counted twice), not the last class read."""
    names = ["003_cracker_box", "005_tomato_soup_can", "005_tomato_soup_can"] + ["006_mustard_bottle"] * 5
    names.append("008_pudding_box")
    fits = [0.93, 0.28, 0.92, 0.81, 0.9, 0.89, 0.85, 0.8, 0.88]
    found = [ObjectEstimate(n, np.zeros(3), iou, 50) for n, iou in zip(names, fits, strict=True)]
    kept = best_fits(found, 8)
    assert [e.name for e in kept] == [n for k, n in enumerate(names) if k != 1]
    assert best_fits(found, 20) == found
