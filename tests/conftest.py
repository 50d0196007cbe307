"""Shared fixtures: a YCB folder found the way users give it, a private asset cache, fixture meshes."""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")


@pytest.fixture(scope="session")
def cache_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("cache")


@pytest.fixture(scope="session")
def ycb_dir() -> Path:
    """The YCB folder of ``$FETCH_TIDY_YCB_DIR``, else the compact copy shipped in the package."""
    from fetch_tidy.scene.compact_set import compact_dir

    path = os.environ.get("FETCH_TIDY_YCB_DIR")
    if path and not Path(path).is_dir():
        pytest.fail(f"FETCH_TIDY_YCB_DIR={path} is not a folder")
    return Path(path) if path else compact_dir()


@pytest.fixture(scope="session")
def full_ycb_dir() -> Path:
    """The full-size YCB folder of ``$FETCH_TIDY_YCB_DIR`` (16k-face meshes); tests of the full files skip without."""
    path = os.environ.get("FETCH_TIDY_YCB_DIR")
    if not path:
        pytest.skip("needs the full-size YCB files: set FETCH_TIDY_YCB_DIR to a YCB folder")
    if not Path(path).is_dir():
        pytest.fail(f"FETCH_TIDY_YCB_DIR={path} is not a folder")
    return Path(path)


@pytest.fixture
def official_ycb():
    """Factory writing a tiny object in the official YCB layout; see :func:`write_official_fixture`."""
    return write_official_fixture


def write_official_fixture(
    root: Path, name: str = "005_tomato_soup_can", size: float = 0.033, height: float = 0.1
) -> Path:
    """Write a tiny object laid out like the official YCB download: NAME/google_16k/{textured.obj,texture_map.png}."""
    base = root / name / "google_16k"
    base.mkdir(parents=True)
    # A box with its footprint off-centre (the official meshes are not centred on their footprint).
    x0, x1, y0, y1, z0, z1 = -size + 0.01, size + 0.01, -size - 0.02, size - 0.02, 0.005, 0.005 + height
    v = [(x, y, z) for z in (z0, z1) for y in (y0, y1) for x in (x0, x1)]
    faces = [
        (1, 2, 4),
        (1, 4, 3),
        (5, 7, 8),
        (5, 8, 6),
        (1, 5, 6),
        (1, 6, 2),
        (3, 4, 8),
        (3, 8, 7),
        (1, 3, 7),
        (1, 7, 5),
        (2, 6, 8),
        (2, 8, 4),
    ]
    lines = [f"v {x} {y} {z}" for x, y, z in v] + ["vt 0 0", "vt 1 0", "vt 1 1", "vt 0 1"]
    lines += [f"f {a}/{1} {b}/{2} {c}/{3}" for a, b, c in faces]
    (base / "textured.obj").write_text("\n".join(lines) + "\n")
    img = np.zeros((64, 64, 3), np.uint8)
    img[:32] = (40, 40, 200)
    img[32:] = (230, 230, 230)
    cv2.imwrite(str(base / "texture_map.png"), img)
    return root


TINY_SETTINGS = {"object_set": "proxy", "min_objects": 2, "max_objects": 4, "control": "joint", "arm_start": "tucked"}


def _tiny_dataset(out: Path, style: str, seed: int, role: str = "train") -> Path:
    import functools

    from fetch_tidy.data.generate import GenerateConfig, generate
    from fetch_tidy.envs import FetchTidyEnv
    from fetch_tidy.scene.tidy import TidyStyle

    cfg = GenerateConfig(pairs=10, views=("top",), size=(48, 32), seed=seed, shard_size=5, role=role)
    kwargs = {**TINY_SETTINGS, "tidy_style": TidyStyle(arrangement=style)}
    generate(
        out, cfg, functools.partial(FetchTidyEnv, **kwargs), {**TINY_SETTINGS, "tidy_style": style}, progress=False
    )
    return out


@pytest.fixture(scope="session")
def tiny_pairs(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """Two tiny paired datasets (proxy objects, top view, 48x32): tidy styles ``rows`` and ``columns``."""
    root = tmp_path_factory.mktemp("pairs")
    return _tiny_dataset(root / "rows", "rows", 1), _tiny_dataset(root / "columns", "columns", 2)


@pytest.fixture(scope="session")
def tiny_weights(tiny_pairs: tuple[Path, Path], tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A weights folder of every stage, each trained two steps on :func:`tiny_pairs` (48x32 images):
    weights that run, not weights that imagine well."""
    from fetch_tidy.imagine.training.export import export_weights
    from fetch_tidy.imagine.training.stages import trainer_class

    root = tmp_path_factory.mktemp("tiny_weights")
    weights = root / "weights"
    tiny = {
        "segment": {"ngf": 4},
        "instances": {"ngf": 4},
        "arrange": {"ngf": 4, "ndf": 4},
        "texture": {"ch": 16, "patch": 8},
        "pix2pix": {"ngf": 4},
        "cyclegan": {"ngf": 4},
    }
    for stage, kw in tiny.items():
        cls = trainer_class(stage)
        cls(tiny_pairs, root / stage, cls.config_class(steps=2, batch=2, **kw)).train(progress=False)
        export_weights(root / stage, weights / f"{stage}.pt")
    (weights / "arrange_no_latent.pt").write_bytes((weights / "arrange.pt").read_bytes())
    return weights
