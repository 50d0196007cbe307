"""The arrangement benchmark: run an agent on seeded episodes, judge the final tables, and report.

Each episode runs in a fresh worker process (with one worker too), so an
episode's result depends only on its seed and settings, never on what ran
before it: ``--workers K``, or a Ray cluster (``backend="ray"``), gives the same
results as a serial run. The driver writes each finished episode, one file
each under ``DIR/episodes/``, as it completes; a rerun with the same settings
skips them (an interrupted run resumes, on either backend).
"""

from __future__ import annotations

import dataclasses
import json
import logging
import tempfile
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from fetch_tidy import checks
from fetch_tidy.agents.base import episode_steps
from fetch_tidy.agents.privileged import GroundTruth
from fetch_tidy.agents.registry import AGENTS
from fetch_tidy.agents.skills.robot import StepHook
from fetch_tidy.atomic import read_json, write_bytes, write_json
from fetch_tidy.errors import ConfigError, StateFileError
from fetch_tidy.harness.film import Film, chain
from fetch_tidy.harness.progress import watch
from fetch_tidy.harness.records import EpisodeRecord, MoveRecord, StageFacts
from fetch_tidy.harness.suites import MAX_EPISODES, suite
from fetch_tidy.harness.summary import summarize
from fetch_tidy.parallel import BackendConfig, Resources
from fetch_tidy.scene.catalog import validate_names
from fetch_tidy.scene.tidy import DEFAULT_STYLE
from fetch_tidy.versions import versions

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class BenchmarkConfig:
    """Settings of one benchmark run.

    Attributes:
        agent: agent name, one of :data:`~fetch_tidy.agents.registry.AGENTS`.
        episodes: number of episodes.
        seed: base seed; episode ``i`` runs on seed ``seed * 1000 + i``.
        suite: a named suite (:data:`~fetch_tidy.harness.suites.SUITES`: ``dev`` to develop
            on, ``test`` only to report on) instead of a base seed; it sets ``seed``.
        objects: (min, max) objects per episode.
        object_set: ``auto``, ``ycb`` or ``proxy``.
        ycb_dir: YCB folder (None: ``$FETCH_TIDY_YCB_DIR`` or the download cache).
        grasp: ``physical`` (friction) or ``attach`` (weld while held).
        workers: parallel worker processes (local backend; None: 1), or the CPUs of the local Ray
            instance the ray backend starts (None: all of this machine's).
        backend: where episodes run: ``local`` or ``ray`` (:mod:`fetch_tidy.parallel`).
        address: ray only: the cluster to join (None: this machine's Ray instance, started if none).
        videos: how many episodes (the first ones) to film as MP4.
        video_episodes: further episode indices to film.
        planner: OMPL planner name.
        object_names: object classes to draw from (None: the env's default set).
        style: the env's tidy style (its canonical goal), and the one the imagined agent is asked for.
        options: the settings the agent declares of its own (its entry's
            :class:`~fetch_tidy.agents.registry.AgentOption`, e.g. the imagined agent's ``imaginer``,
            ``estimator``, ``reader``, ``initial_poses``, ``depth``); those not given take their
            defaults, so after construction it holds every one of them. :meth:`of` takes them as
            keywords beside the fields.
    """

    agent: str = "oracle"
    episodes: int = 10
    seed: int = 0
    objects: tuple[int, int] = (4, 8)
    object_set: str = "auto"
    ycb_dir: str | None = None
    grasp: str = "physical"
    workers: int | None = None
    videos: int = 0
    video_episodes: tuple[int, ...] = ()
    planner: str = "RRTConnect"
    object_names: tuple[str, ...] | None = None
    style: str = DEFAULT_STYLE
    suite: str | None = None
    backend: str = "local"
    address: str | None = None
    options: Mapping[str, Any] = field(default_factory=dict)

    @classmethod
    def of(cls, **settings: Any) -> BenchmarkConfig:
        """A config from flat settings: its fields, and the agent's options beside them
        (``BenchmarkConfig.of(agent="imagined", imaginer="rule")``)."""
        names = {f.name for f in dataclasses.fields(cls)} - {"options"}
        fields = {k: v for k, v in settings.items() if k in names}
        options = {**settings.get("options", {}), **{k: v for k, v in settings.items() if k not in names | {"options"}}}
        for key in ("objects", "video_episodes", "object_names"):
            if isinstance(fields.get(key), list):
                fields[key] = tuple(fields[key])
        return cls(**fields, options=options)

    @classmethod
    def from_key(cls, key: Mapping[str, Any], **overrides: Any) -> BenchmarkConfig:
        """The config a stored :meth:`key` (or a results file's ``settings``) was made from, with
        ``overrides``; options its agent does not declare are left out (an older key holds the
        imagined agent's for every agent)."""
        settings = {**key, **overrides}
        declared = {o.name for o in AGENTS.get(str(settings.get("agent", "oracle"))).options}
        names = {f.name for f in dataclasses.fields(cls)}
        kept = {k: v for k, v in settings.items() if k in names or k in declared}
        return cls.of(**kept)

    def __post_init__(self) -> None:
        if self.suite is not None:
            named = suite(self.suite)
            if self.seed not in (0, named.base_seed):
                raise ConfigError(f"suite={self.suite!r} sets the seed ({named.base_seed}); give no seed={self.seed}")
            if self.episodes > MAX_EPISODES:
                raise ConfigError(f"episodes={self.episodes}; a suite holds at most {MAX_EPISODES}")
            object.__setattr__(self, "seed", named.base_seed)
        checks.choice("agent", self.agent, AGENTS.names())
        if not isinstance(self.options, Mapping):
            raise ConfigError(f"options={self.options!r}; need a mapping of the agent's option names to values")
        object.__setattr__(self, "options", AGENTS.get(self.agent).resolve(self.agent, self.options))
        self.agent_config()  # bad variants fail here, with their message
        if self.episodes < 1 or self.videos < 0:
            raise ConfigError("episodes must be >= 1, videos >= 0")
        self.backend_config()  # a bad backend, worker count or address fails here
        bad = [i for i in self.video_episodes if not 0 <= i < self.episodes]
        if bad:
            raise ConfigError(f"video episodes {bad}; allowed: 0 to {self.episodes - 1}")
        if self.object_names is not None:
            validate_names(tuple(self.object_names))
        lo, hi = self.objects
        if not 1 <= lo <= hi <= 10:
            raise ConfigError(f"objects={lo}-{hi}; need 1 <= MIN <= MAX <= 10")

    def agent_config(self) -> Any:
        """The agent's settings (e.g. an ``OracleConfig`` or an ``ImaginedConfig``), from its registry entry."""
        return AGENTS.get(self.agent).settings(self)

    def backend_config(self) -> BackendConfig:
        """Where the episodes run."""
        return BackendConfig(self.backend, self.workers, self.address)

    def label(self) -> str:
        """A short name of the agent variant, e.g. ``imagined (rule, geometric, depth)``."""
        return AGENTS.get(self.agent).label(self)

    def episode_seed(self, index: int) -> int:
        """Seed of episode ``index``."""
        return self.seed * 1000 + index

    def flat(self) -> dict[str, Any]:
        """Every setting, the agent's options beside the fields (what ``results.json`` records)."""
        d = dataclasses.asdict(self)
        d.update(d.pop("options"))
        return d

    def key(self) -> dict[str, Any]:
        """The settings that decide results (a resumed run must match them)."""
        d = self.flat()
        for k in ("workers", "videos", "video_episodes", "episodes", "backend", "address"):
            d.pop(k)
        result: dict[str, Any] = json.loads(json.dumps(d))  # as stored: tuples become lists
        return result


def make_env(cfg: BenchmarkConfig, render: bool) -> Any:
    """The env of a run's episodes (``render``: with the video camera), not yet reset."""
    import gymnasium as gym

    import fetch_tidy  # noqa: F401  (registers the env)

    kwargs: dict[str, Any] = {
        "object_set": cfg.object_set,
        "ycb_dir": cfg.ycb_dir,
        "min_objects": cfg.objects[0],
        "max_objects": cfg.objects[1],
        "control": "joint",
    }
    if cfg.object_names is not None:
        kwargs["objects"] = cfg.object_names
    if cfg.style != DEFAULT_STYLE:
        from fetch_tidy.scene.tidy import TidyStyle

        kwargs["tidy_style"] = TidyStyle(arrangement=cfg.style)
    if render:
        kwargs.update(render_mode="rgb_array", render_size=(512, 384))
    steps = episode_steps(cfg.objects[1], kwargs)
    return gym.make("FetchTidy-v0", max_episode_steps=steps, **kwargs)


def make_agent(cfg: BenchmarkConfig, seed: int) -> Any:
    """The agent of a run, as its registry entry makes it from the run's settings (``seed``: its planner's)."""
    return AGENTS.get(cfg.agent).make(cfg.agent_config(), seed)


def run_one(
    cfg: BenchmarkConfig,
    index: int,
    video_path: str | None,
    progress: bool = False,
    watcher: Callable[[Any], StepHook] | None = None,
) -> EpisodeRecord:
    """Run and judge episode ``index``; its record (``results.json`` holds its :meth:`~EpisodeRecord.to_json`).

    ``progress`` shows a bar of the episode (``fetch-tidy tidy``); benchmark workers run without.
    ``watcher``, given the env once it is reset, returns a hook called after each of its steps
    (e.g. the failure analysis photographing a grasp)."""
    from fetch_tidy.harness.attribution import attributed, stage_record
    from fetch_tidy.judges.final import judge_final, judge_near

    seed = cfg.episode_seed(index)
    env = make_env(cfg, render=video_path is not None)
    agent = None
    try:
        camera = Film(env, video_path)
        obs, info = env.reset(seed=seed)
        truth = GroundTruth.of(env)  # to judge by, never handed to the agent
        initial = truth.poses()
        camera.shoot()
        agent = make_agent(cfg, seed)
        hook = camera.on_step if watcher is None else chain(camera.on_step, watcher(env))
        report, wall = watch(agent, env, obs, hook, progress)
        names, final, verdict, tidy = judge_final(truth)
        near = judge_near(cfg.style, names, initial, final, truth)
        seen = report.perception
        stages = None if seen is None else stage_record(names, seen, initial, truth.goals)
        camera.finish()
    finally:
        env.close()
        if agent is not None and hasattr(agent, "close"):
            agent.close()
    return attributed(_record(index, seed, names, verdict, tidy, report, wall, near, video_path, stages))


def _record(
    index: int,
    seed: int,
    names: list[str],
    verdict: Any,
    tidy: Any,
    report: Any,
    wall: float,
    near: dict[str, Any],
    video: str | None,
    stages: StageFacts | None,
) -> EpisodeRecord:
    """The judged outcome and the agent's moves, plans and times of one episode (no failure stage yet)."""
    plans = report.plans
    return EpisodeRecord(
        index=index,
        seed=seed,
        n_objects=len(names),
        objects=names,
        success=verdict.success,
        tidy=tidy.tidy,
        untidy_reasons=list(tidy.reasons),
        placement_rate=verdict.placement_rate,
        placed=[o.placed for o in verdict.objects],
        position_error_m=[round(o.position_error, 5) for o in verdict.objects],
        yaw_error_deg=[None if o.yaw_error_deg is None else round(o.yaw_error_deg, 2) for o in verdict.objects],
        upright=[o.upright for o in verdict.objects],
        on_table=[o.on_table for o in verdict.objects],
        overlaps=verdict.overlaps,
        moves_deferred=sum(not m.executed for m in report.moves),
        move_log=[MoveRecord.of(m) for m in report.moves],
        plans=len(plans),
        plans_succeeded=sum(p.success for p in plans),
        plans_escalated=sum(p.success and p.attempts > 1 for p in plans),
        planning_times_s=[round(p.planning_time, 6) for p in plans],
        planning_wall_time_s=round(sum(p.planning_time for p in plans), 4),
        planning_wall_clock_nets=sum(p.wall_clock_nets for p in plans),
        step_wall_time_s=round(report.step_wall_time, 4),
        episode_wall_time_s=round(wall, 3),
        sim_time_s=round(report.sim_time, 2),
        truncated=report.truncated,
        gave_up=report.gave_up,
        carry_m=near["carry_m"],
        canonical_carry_m=near["canonical_carry_m"],
        tidy_near=near["tidy_near"],
        not_near_reasons=near.get("not_near_reasons"),
        video=video,
        stages=stages,
    )


def _episode_task(job: tuple[BenchmarkConfig, int, str | None]) -> tuple[EpisodeRecord, bytes | None]:
    """Run one episode; its record and its MP4's bytes (filmed into a scratch file where the task runs:
    the driver, which may be on another machine, writes both)."""
    cfg, index, video = job
    if video is None:
        return run_one(cfg, index, None), None
    with tempfile.TemporaryDirectory(prefix="fetch-tidy-film-") as scratch:
        film = Path(scratch) / Path(video).name
        record = run_one(cfg, index, str(film))
        return dataclasses.replace(record, video=video), film.read_bytes()


def _same_run(stored: Any, cfg: BenchmarkConfig) -> bool:
    """Whether a stored :meth:`~BenchmarkConfig.key` is that of ``cfg`` (a key from before the
    agents declared their options holds every agent's; those its agent lacks do not count)."""
    if not isinstance(stored, dict):
        return False
    try:
        return BenchmarkConfig.from_key(stored).key() == cfg.key()
    except (ConfigError, TypeError):
        return False


def _claim(out: Path, cfg: BenchmarkConfig) -> None:
    """Write ``cfg``'s key to ``out/settings.json``; a folder holding another run's is refused."""
    key_file = out / "settings.json"
    if key_file.exists():
        what = (
            f"delete {key_file} only if the episodes in {out / 'episodes'} were made by this same command, "
            "else use another --out"
        )
        if not _same_run(read_json(key_file, what), cfg):
            raise ConfigError(f"{out} holds a run with other settings ({key_file}); choose another --out or delete it")
    write_json(key_file, cfg.key())


def _pending(
    cfg: BenchmarkConfig, out: Path
) -> tuple[dict[int, EpisodeRecord], list[tuple[BenchmarkConfig, int, str | None]]]:
    """The records already in ``out/episodes`` (a broken one is run again) and the jobs of the others."""
    records: dict[int, EpisodeRecord] = {}
    jobs: list[tuple[BenchmarkConfig, int, str | None]] = []
    for i in range(cfg.episodes):
        f = out / "episodes" / f"ep{i:04d}.json"
        if f.exists():
            try:
                records[i] = EpisodeRecord.from_json(read_json(f))
                continue
            except StateFileError as exc:
                log.warning("%s; running that episode again", exc)
        filmed = i < cfg.videos or i in cfg.video_episodes
        video = str(out / "videos" / f"ep{i:04d}_seed{cfg.episode_seed(i)}.mp4") if filmed else None
        jobs.append((cfg, i, video))
    return records, jobs


def run_benchmark(cfg: BenchmarkConfig, out: str | Path, progress: bool = True) -> dict[str, Any]:
    """Run (or resume) the benchmark into ``out``; return the results written to ``out/results.json``."""
    out = Path(out)
    ep_dir = out / "episodes"
    ep_dir.mkdir(parents=True, exist_ok=True)
    make_env(cfg, render=False).close()  # bad settings (objects, YCB folder) fail here, with their message
    _claim(out, cfg)
    records, jobs = _pending(cfg, out)
    if records:
        log.info("resuming: %d of %d episodes already done", len(records), cfg.episodes)
    t_start = time.perf_counter()
    with cfg.backend_config().make() as backend:
        ran_on = backend.describe()
        t0 = time.perf_counter()
        bar = tqdm(total=cfg.episodes, initial=len(records), desc=f"{cfg.agent} {cfg.object_set}", disable=not progress)
        # Each episode in a process of its own: its result depends on its seed alone.
        for _, (rec, mp4) in backend.run(_episode_task, jobs, Resources(cpus=1), fresh_process=True):
            if mp4 is not None and rec.video is not None:
                write_bytes(rec.video, mp4)
            write_json(ep_dir / f"ep{rec.index:04d}.json", rec.to_json(), indent=None)  # atomic: complete or absent
            records[rec.index] = rec
            bar.update(1)
            bar.set_postfix(success=f"{np.mean([r.success for r in records.values()]):.0%}")
        bar.close()
        wall = time.perf_counter() - t0
    episodes = [records[i] for i in range(cfg.episodes)]
    results = {
        "settings": cfg.flat(),
        "run": {
            **ran_on,
            "episodes_run": len(jobs),
            "startup_s": round(t0 - t_start, 2),
            "wall_time_s": round(wall, 2),
        },
        "versions": versions(),
        "summary": summarize(episodes),
        "episodes": [e.to_json() for e in episodes],
    }
    write_json(out / "results.json", results)
    from fetch_tidy.harness.report import write_report

    write_report(results, out)
    return results
