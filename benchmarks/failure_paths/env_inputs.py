"""Bad inputs to FetchTidy-v0: its settings, its table and tidy style, reset options, actions, renders,
arrange and attach, the reward. Each must be a clear error: fetch-tidy's own exception (or
Gymnasium's ``ResetNeeded``) whose message names the input."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from gymnasium.error import ResetNeeded

from benchmarks.failure_paths import Case
from fetch_tidy.errors import FetchTidyError

SMALL = {"object_set": "proxy", "min_objects": 2, "max_objects": 3}
#: Numeric settings and, for each, values outside what it allows.
NUMBERS = ("min_objects", "max_objects", "texture_size", "mesh_faces", "n_substeps", "ee_step")
NUMBERS += ("distance_threshold", "settle_max_steps", "settle_speed")
BAD_NUMBERS: tuple[Any, ...] = (math.nan, math.inf, -math.inf, -1, 10**12, "3", None, [1], True)
CHOICES = ("object_set", "control", "reward_type", "arm_start", "obs_camera", "render_camera")
BAD_CHOICES: tuple[Any, ...] = ("bogus", 3, None, "")
SIZES = ("obs_size", "render_size")
BAD_SIZES: tuple[Any, ...] = ((0, 0), (-1, 5), (10**9, 1), "128x96", (128,), (math.nan, 96))


def clear(*words: str) -> Callable[[Any], bool]:
    """A judge: the outcome is fetch-tidy's own error (or ``ResetNeeded``) whose message holds ``words``."""

    def judge(outcome: Any) -> bool:
        return isinstance(outcome, (FetchTidyError, ResetNeeded)) and all(w in str(outcome) for w in words)

    return judge


def cases(env: Any) -> list[Case]:
    """Every env-input case; ``env`` is a small env, reset by the cases that need an episode."""
    from fetch_tidy.envs import FetchTidyConfig

    out = [
        Case("env", f"{name}={v!r}", lambda n=name, v=v: FetchTidyConfig(**{n: v}), clear(name))
        for name in NUMBERS
        for v in BAD_NUMBERS
    ]
    out += [
        Case("env", f"{name}={v!r}", lambda n=name, v=v: FetchTidyConfig(**{n: v}), clear(name))
        for name in CHOICES
        for v in BAD_CHOICES
    ]
    out += [
        Case("env", f"{name}={v!r}", lambda n=name, v=v: FetchTidyConfig(**{n: v}), clear(name))
        for name in SIZES
        for v in BAD_SIZES
    ]
    for name, v in (("objects", "003_cracker_box"), ("objects", ["bogus"]), ("objects", 3), ("objects", [None])):
        out.append(Case("env", f"{name}={v!r}", lambda n=name, v=v: FetchTidyConfig(**{n: v}), clear()))
    for v in ("rgb", ["ir"], 3, [None]):
        out.append(Case("env", f"image_obs={v!r}", lambda v=v: FetchTidyConfig(image_obs=v), clear("image_obs")))
    return out + _table_and_style() + _env_calls(env) + _rewards(env)


def _table_and_style() -> list[Case]:
    from fetch_tidy.scene.table import Table
    from fetch_tidy.scene.tidy import TidyStyle

    tables: list[tuple[str, dict[str, Any]]] = [
        ("height", {"height": math.nan}),
        ("height", {"height": math.inf}),
        ("height", {"height": -1.0}),
        ("height", {"height": "a"}),
        ("half_size", {"half_size": "ab"}),
        ("half_size", {"half_size": (math.inf, math.inf)}),
        ("half_size", {"half_size": (0.0, 1.0)}),
        ("half_size", {"half_size": (1.0,)}),
        ("center", {"center": (math.nan, 0.0)}),
        ("margin", {"margin": math.nan}),
        ("margin", {"margin": -1.0}),
        ("reach", {"reach": (0.7, 0.3)}),
        ("work_half_width", {"work_half_width": 0.0}),
    ]
    out = [Case("env", f"Table({kw})", lambda kw=kw: Table(**kw), clear("table", word)) for word, kw in tables]
    styles: list[tuple[str, dict[str, Any]]] = [
        ("gap", {"gap": "a"}),
        ("gap", {"gap": math.nan}),
        ("gap", {"gap": -1.0}),
        ("gap", {"gap": 10.0}),
        ("group_gap", {"group_gap": math.nan}),
        ("row_gap", {"row_gap": math.inf}),
        ("arrangement", {"arrangement": "zig"}),
    ]
    out += [Case("env", f"TidyStyle({kw})", lambda kw=kw: TidyStyle(**kw), clear(word)) for word, kw in styles]
    return out


def _env_calls(env: Any) -> list[Case]:
    from fetch_tidy.envs import FetchTidyEnv

    def fresh(call: Callable[[Any], Any]) -> Callable[[], Any]:
        def run() -> Any:
            e = FetchTidyEnv(**SMALL)
            try:
                return call(e)
            finally:
                e.close()

        return run

    def reset_then(call: Callable[[Any], Any]) -> Callable[[], Any]:
        def run() -> Any:
            env.reset(seed=0)
            return call(env)

        return run

    out = [
        Case("env", "render_mode='human'", lambda: FetchTidyEnv(render_mode="human", **SMALL), clear("render_mode")),
        Case("env", "render_mode='bogus'", lambda: FetchTidyEnv(render_mode="bogus", **SMALL), clear("render_mode")),
        Case("env", "config='abc'", lambda: FetchTidyEnv(config="abc"), clear("config")),
        Case("env", "config=5", lambda: FetchTidyEnv(config=5), clear("config")),
        Case("env", "colour=1 (unknown setting)", lambda: FetchTidyEnv(colour=1), clear("colour")),
        Case("env", "step() before reset()", fresh(lambda e: e.step(np.zeros(9))), clear("reset")),
        Case("env", "arrange() before reset()", fresh(lambda e: e.arrange(np.zeros((2, 3)))), clear("reset")),
        Case("env", "attach(0) before reset()", fresh(lambda e: e.attach(0)), clear("reset")),
    ]
    for options in ("abc", [1, 2], 5, {"objects": "x"}, {"objects": ["bogus"]}, {"n_objects": 99}):
        out.append(Case("env", f"reset(options={options!r})", lambda o=options: env.reset(seed=0, options=o), clear()))
    for options in ({"n_objects": "x"}, {"colour": 1}, {"objects": ["004_sugar_box"], "n_objects": 3}):
        out.append(Case("env", f"reset(options={options!r})", lambda o=options: env.reset(seed=0, options=o), clear()))
    actions: list[Any] = ["abc", [[1, 2], [3]], [math.nan] * 9, [math.inf] * 9, np.zeros(3), np.zeros((9, 1))]
    actions += [None, {"a": 1}]
    out += [Case("env", f"step({a!r:.40})", reset_then(lambda e, a=a: e.step(a)), clear("action")) for a in actions]
    for w, h in ((64.5, 48), ("64", 48), (64, None), (0, 48), (10**6, 48)):
        call = reset_then(lambda e, w=w, h=h: e.render_images("head", w, h))
        out.append(Case("env", f"render_images(width={w!r}, height={h!r})", call, clear("render size")))
    out.append(
        Case(
            "env", "render_images('nowhere')", reset_then(lambda e: e.render_images("nowhere", 64, 48)), clear("camera")
        )
    )
    out.append(
        Case(
            "env",
            "render_images(modalities='rgb')",
            reset_then(lambda e: e.render_images("head", 64, 48, "rgb")),
            clear("modalities"),
        )
    )
    out.append(
        Case(
            "env",
            "render_images(modalities=('ir',))",
            reset_then(lambda e: e.render_images("head", 64, 48, ("ir",))),
            clear("modality"),
        )
    )
    for poses in ("abc", np.zeros((1, 3)), [[math.nan, 0, 0]] * 3, None):
        out.append(
            Case("env", f"arrange({poses!r:.40})", reset_then(lambda e, p=poses: e.arrange(p)), clear("arrange"))
        )
    for slot in (1.5, -1, 99, "a"):
        out.append(Case("env", f"attach({slot!r})", reset_then(lambda e, s=slot: e.attach(s)), clear("attach")))
    return out


def _rewards(env: Any) -> list[Case]:
    def reward(a: Any, d: Any) -> Callable[[], Any]:
        return lambda: env.compute_reward(a, d, {})

    n = 3 * env.config.max_objects
    good = np.zeros(n)
    nan, inf = good.copy(), good.copy()
    nan[0], inf[1] = math.nan, math.inf
    bad: list[tuple[str, Any, Any]] = [
        ("NaN achieved goal", nan, good),
        ("inf achieved goal", inf, good),
        ("NaN desired goal", good, nan),
        ("NaN in one row of a batch", np.stack([good, nan]), np.stack([good, good])),
        ("(0., 0.)", (0.0, 0.0), good),
        ("(None, None)", (None, None), good),
        ("'abc'", "abc", good),
        ("two slots of eight", np.zeros(6), np.zeros(6)),
        ("shapes differ", np.zeros((2, n)), good),
        ("a scalar", 0.0, 0.0),
    ]
    return [Case("env", f"compute_reward: {name}", reward(a, d), clear("goal")) for name, a, d in bad]
