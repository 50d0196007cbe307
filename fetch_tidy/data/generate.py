"""Generate paired messy/tidy scenes: a messy table as FetchTidy-v0's reset makes it, and its tidy twin.

The generator gets an env factory from its caller (the command line passes one that builds
``FetchTidy-v0``), so this library module does not depend on the env package. Pair ``i``
of a run with seed ``S`` is drawn from seed ``(S, i)`` alone: shards can be made in any
order, by any worker, and a resumed run makes the same data as an uninterrupted one. A set's
role and the object multisets it may hold (:mod:`fetch_tidy.data.protocol`) choose the seed
stream and which draws it keeps: a draw whose multiset the set may not hold is drawn again from
``(S, i, k)``, ``k = 1, 2, ...``. A shard is made by a task of a backend (:mod:`fetch_tidy.parallel`:
local processes or a Ray cluster) and written, with the manifest, by the driver as it arrives.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from tqdm import tqdm

from fetch_tidy import checks
from fetch_tidy import constants as C
from fetch_tidy.data.protocol import MAX_DRAWS, MULTISETS, ROLES, admits, pair_seed
from fetch_tidy.data.shards import FORMAT_VERSION, intact_shard, read_manifest, shard_path, write_manifest, write_shard
from fetch_tidy.errors import ConfigError
from fetch_tidy.parallel import BackendConfig, Resources
from fetch_tidy.rendering import camera_extrinsics, camera_intrinsics
from fetch_tidy.scene.catalog import object_info
from fetch_tidy.scene.tidy import TidyStyle
from fetch_tidy.versions import versions

log = logging.getLogger(__name__)

#: The views of a pair by default: what the robot sees, and the thesis's four fixed cameras.
DEFAULT_VIEWS: tuple[str, ...] = (C.HEAD_CAMERA, *C.SCENE_CAMERAS)
#: Default image size (width, height): what 2 CPU cores can train the goal-imagination models on in hours.
TRAINING_SIZE = (128, 96)


@dataclass(frozen=True)
class GenerateConfig:
    """What to generate.

    Attributes:
        pairs: number of messy/tidy pairs.
        views: camera names to render, each for both scenes.
        size: (width, height) of every image.
        seed: base seed; pair ``i`` comes from ``(seed, i)``.
        shard_size: pairs per shard file.
        workers: parallel worker processes (local backend; None: 1), or the CPUs of the local Ray
            instance the ray backend starts (None: all of this machine's).
        role: ``train`` (learned from, chosen on) or ``test`` (frozen; its own seed stream).
        multisets: object multisets the set holds: ``all``, ``seen`` (never a held-out one: what a
            training set of the protocol holds) or ``unseen`` (only held-out ones).
        backend: where shards are made: ``local`` or ``ray``.
        address: ray only: the cluster to join (None: this machine's Ray instance, started if none).
    """

    pairs: int
    views: tuple[str, ...] = DEFAULT_VIEWS
    size: tuple[int, int] = TRAINING_SIZE
    seed: int = 0
    shard_size: int = 50
    workers: int | None = None
    role: str = "train"
    multisets: str = "all"
    backend: str = "local"
    address: str | None = None

    def __post_init__(self) -> None:
        if self.pairs < 1:
            raise ConfigError(f"pairs={self.pairs}; need at least 1")
        if not self.views:
            raise ConfigError(f"no views; choose from {', '.join(C.CAMERAS)}")
        for v in self.views:
            checks.choice("view", v, C.CAMERAS)
        if len(self.size) != 2 or min(self.size) < 8 or max(self.size) > 1920:
            raise ConfigError(f"size={self.size}; need (width, height) from 8 to 1920")
        if self.shard_size < 1:
            raise ConfigError(f"shard_size={self.shard_size}; need at least 1")
        self.backend_config()  # a bad backend, worker count or address fails here
        checks.choice("role", self.role, ROLES)
        checks.choice("multisets", self.multisets, MULTISETS)

    def backend_config(self) -> BackendConfig:
        """Where the shards are made."""
        return BackendConfig(self.backend, self.workers, self.address)

    @property
    def n_shards(self) -> int:
        """Number of shard files."""
        return -(-self.pairs // self.shard_size)

    def pair_seed(self, index: int, draw: int = 0) -> int:
        """Env seed of draw ``draw`` of pair ``index`` (:func:`fetch_tidy.data.protocol.pair_seed`)."""
        return pair_seed(self.seed, index, self.role, draw)


def _render_scene(env: Any, views: Sequence[str], size: tuple[int, int]) -> dict[str, np.ndarray]:
    w, h = size
    m, d = env.model, env.data
    out: dict[str, list[np.ndarray]] = {k: [] for k in ("rgb", "semantic", "instance", "depth", "extrinsics")}
    poses_cam = []
    poses = env.object_poses()
    for view in views:
        img = env.render_images(view, w, h, ("rgb", "depth", "segmentation"))
        cam = env.scene.camera_ids[view]
        ext = camera_extrinsics(d, cam)
        out["rgb"].append(img["rgb"])
        out["semantic"].append(img["segmentation"][0].astype(np.uint8))
        out["instance"].append(img["segmentation"][1].astype(np.uint8))
        out["depth"].append(img["depth"].astype(np.float16))
        out["extrinsics"].append(ext)
        poses_cam.append([ext @ _pose_matrix(p) for p in poses])
    res = {k: np.stack(v) for k, v in out.items()}
    res["poses"] = poses
    res["poses_camera"] = np.array(poses_cam).reshape(len(views), len(poses), 4, 4)
    res["intrinsics"] = np.stack([camera_intrinsics(m, env.scene.camera_ids[v], w, h) for v in views])
    return res


def _pose_matrix(pose: np.ndarray) -> np.ndarray:
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, pose[3:])
    out = np.eye(4)
    out[:3, :3] = mat.reshape(3, 3)
    out[:3, 3] = pose[:3]
    return out


def make_pair(env: Any, cfg: GenerateConfig, index: int) -> dict[str, np.ndarray]:
    """Pair ``index``: the messy scene of its seed and the same objects placed by the tidy rule, rendered."""
    for draw in range(MAX_DRAWS):
        seed = cfg.pair_seed(index, draw)
        env.reset(seed=seed)
        if admits(cfg.multisets, env.object_names):
            break
    else:
        raise ConfigError(
            f"pair {index}: no object multiset in {MAX_DRAWS} draws is one a {cfg.multisets!r} set may hold with "
            "these objects and counts; widen --objects or the object set"
        )
    messy = _render_scene(env, cfg.views, cfg.size)
    env.arrange(env.goal_poses)
    tidy = _render_scene(env, cfg.views, cfg.size)
    n_max = env.config.max_objects
    n = len(env.object_names)
    classes = np.full(n_max, -1, np.int16)
    classes[:n] = [object_info(nm).class_id for nm in env.object_names]
    pair: dict[str, np.ndarray] = {}
    for key in ("rgb", "semantic", "instance", "depth", "extrinsics"):
        pair[key] = np.stack([messy[key], tidy[key]])
    poses = np.zeros((2, n_max, 7))
    poses[0, :n], poses[1, :n] = messy["poses"], tidy["poses"]
    cam = np.zeros((2, len(cfg.views), n_max, 4, 4))
    cam[0, :, :n], cam[1, :, :n] = messy["poses_camera"], tidy["poses_camera"]
    pair.update(
        poses=poses,
        poses_camera=cam,
        classes=classes,
        n_objects=np.array(n),
        intrinsics=messy["intrinsics"],
        pair_index=np.array(index),
        seed=np.array(seed, dtype=np.int64),
    )
    return pair


#: Settings of a run that do not change what it makes (left out of the manifest: a run may resume another's).
EXECUTION = ("workers", "backend", "address")


def _make_shard(job: tuple[Callable[[], Any], GenerateConfig, int]) -> tuple[int, dict[str, np.ndarray]]:
    """Make one shard's pairs; (shard index, arrays). The driver writes it."""
    make_env, cfg, shard = job
    env = make_env()
    try:
        lo, hi = shard * cfg.shard_size, min(cfg.pairs, (shard + 1) * cfg.shard_size)
        pairs = [make_pair(env, cfg, i) for i in range(lo, hi)]
    finally:
        env.close()
    arrays = {k: np.stack([p[k] for p in pairs]) for k in pairs[0] if k != "intrinsics"}
    arrays["intrinsics"] = pairs[0]["intrinsics"]
    return shard, arrays


def generate(
    out: str | Path,
    cfg: GenerateConfig,
    make_env: Callable[[], Any],
    env_settings: dict[str, Any],
    progress: bool = True,
) -> dict[str, Any]:
    """Generate (or resume) the dataset ``cfg`` into ``out``; return its manifest.

    Args:
        out: dataset folder (created).
        cfg: what to generate.
        make_env: picklable factory of the env that makes the scenes (FetchTidy-v0 in joint
            mode, arm tucked away from the table).
        env_settings: the env's settings, recorded in the manifest (object set, object counts, ...).
    """
    root = Path(out)
    try:
        root.mkdir(parents=True, exist_ok=True)
        probe = root / ".write-test"
        probe.write_text("ok")
        probe.unlink()
    except OSError as exc:
        raise ConfigError(f"cannot write the dataset to {root}: {exc.strerror or exc}") from None
    params = {
        "format_version": FORMAT_VERSION,
        "generation": {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(cfg).items() if k not in EXECUTION},
        "env": env_settings,
    }
    hashes = _intact_shards(root, params, cfg.n_shards)
    manifest = {
        **params,
        "package_version": _version(),
        "versions": versions(),
        "complete": False,
        "shard_sha256": hashes,
    }
    write_manifest(root, manifest)
    todo = [i for i in range(cfg.n_shards) if str(i) not in hashes]
    done_pairs = cfg.pairs - sum(min(cfg.pairs, (i + 1) * cfg.shard_size) - i * cfg.shard_size for i in todo)
    t0 = time.perf_counter()
    bar = tqdm(total=cfg.pairs, initial=done_pairs, unit="pair", desc="pairs", disable=not progress)
    jobs = [(make_env, cfg, i) for i in todo]
    with cfg.backend_config().make() as backend:
        ran_on = backend.describe()
        for _, (shard, arrays) in backend.run(_make_shard, jobs, Resources(cpus=1)):
            hashes[str(shard)] = write_shard(root, shard, arrays)  # atomic
            manifest["shard_sha256"] = dict(sorted(hashes.items(), key=lambda kv: int(kv[0])))
            write_manifest(root, manifest)
            bar.update(len(arrays["pair_index"]))
    bar.close()
    made = cfg.pairs - done_pairs
    manifest.update(
        complete=True,
        last_run={"pairs_made": made, "seconds": round(time.perf_counter() - t0, 2), **ran_on},
    )
    write_manifest(root, manifest)
    return manifest


def remake_command(root: str | Path) -> str:
    """The ``fetch-tidy data generate`` command that makes the dataset ``root`` again, pair for pair
    (its shards, and so its digests, the same on the versions its manifest records), read from its
    manifest: what a log of the set gives so that anyone can rebuild and check it."""
    m = read_manifest(Path(root))
    gen, env = m["generation"], m.get("env", {})
    width, height = gen["size"]
    parts = [
        f"fetch-tidy data generate --out {root} --pairs {gen['pairs']} --views {','.join(gen['views'])}",
        f"--size {width}x{height} --seed {gen['seed']}",
        f"--objects {env['min_objects']}-{env['max_objects']}",
        f"--style {env.get('tidy_style', TidyStyle().arrangement)} --role {gen.get('role', 'train')}",
        f"--multisets {gen.get('multisets', 'all')}",
    ]
    if "tidy_gap" in env:
        parts.append(f"--gap {env['tidy_gap']}")
    if env.get("object_set", "auto") != "auto":
        parts.append(f"--object-set {env['object_set']}")
    if env.get("ycb_dir"):
        parts.append(f"--ycb-dir {env['ycb_dir']}")
    parts.append(f"--shard-size {gen['shard_size']}")
    return " ".join(parts)


def _intact_shards(root: Path, params: dict[str, Any], n_shards: int) -> dict[str, str]:
    """SHA-256 by shard index (as a string) of the shards of ``root`` that are whole; damaged ones are
    logged (and made again by the caller). A manifest of other settings is an error."""
    recorded: dict[str, str] = {}
    if (root / "manifest.json").exists():
        old = read_manifest(root)
        if {k: old.get(k) for k in params} != params:
            raise ConfigError(f"{root} holds a dataset made with other settings; choose another --out or delete it")
        recorded = dict(old.get("shard_sha256") or {})
    for stale in root.glob(".shard-*.part.npz"):  # left by a run that was killed while writing
        stale.unlink()
    hashes: dict[str, str] = {}
    damaged = []
    for i in range(n_shards):
        digest = intact_shard(root, i, recorded.get(str(i)))
        if digest is not None:
            hashes[str(i)] = digest
        elif shard_path(root, i).exists():
            damaged.append(shard_path(root, i).name)
    if damaged:
        log.warning("%s: %d damaged shard(s) made again: %s", root, len(damaged), ", ".join(damaged))
    return hashes


def _version() -> str:
    try:
        return metadata.version("fetch-tidy")
    except metadata.PackageNotFoundError:
        return "unknown"
