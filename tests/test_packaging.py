"""The wheel, as a user of the published package gets it: every module, every weight, the compact YCB set."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import venv
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# Runs in a fresh virtual environment that sees the wheel's files and this environment's dependencies,
# never the source tree: it imports every module and imagines one tidy table of the shipped objects.
PROBE = """
import importlib, pkgutil, sys
from pathlib import Path
import fetch_tidy
assert Path(fetch_tidy.__file__).is_relative_to(Path(sys.argv[1])), fetch_tidy.__file__
names = [m.name for m in pkgutil.walk_packages(fetch_tidy.__path__, "fetch_tidy.") if not m.name.endswith("__main__")]
for name in names:
    importlib.import_module(name)
from fetch_tidy.envs import FetchTidyEnv
from fetch_tidy.imagine.arranging import ArrangingImaginer
from fetch_tidy.counting import count_objects
env = FetchTidyEnv(control="joint", arm_start="tucked", cache_dir=sys.argv[2])
env.reset(seed=11)
assert "compact copy" in env.scene.library.describe(), env.scene.library.describe()
imaginer = ArrangingImaginer("ours")
w, h = imaginer.size
goal = imaginer.imagine(env.render_images("top", w, h, ("rgb",))["rgb"])
found = sum(count_objects(goal.tidy_mask, imaginer.object_area).values())
print("modules", len(names), "objects", len(env.object_names), "imagined", found)
env.close()
"""


# What a clean checkout does not hold at its top: build outputs (a stale build/ would leak into the
# wheel), environments, caches, data.
NOT_SOURCE = {".git", ".venv", "build", "dist", "out", "data", "runs", ".ci-cache", ".pytest_cache", ".ruff_cache"}


def _not_source(folder: str, names: list[str]) -> set[str]:
    top = {n for n in names if n in NOT_SOURCE} if Path(folder) == ROOT else set()
    return top | {n for n in names if n == "__pycache__" or n.endswith(".egg-info")}


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    src = tmp_path_factory.mktemp("src") / "fetch-tidy"
    shutil.copytree(ROOT, src, ignore=_not_source)
    out = tmp_path_factory.mktemp("wheel")
    cmd = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(out), str(src)]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    (path,) = out.glob("fetch_tidy-*.whl")
    return path


def test_wheel_holds_every_module_weight_and_object(wheel: Path) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    sources = [p for top in ("fetch_tidy", "envs", "agents", "assets") for p in (ROOT / top).rglob("*.py")]
    missing = []
    for src in sources:
        rel = src.relative_to(ROOT)
        inside = rel if rel.parts[0] == "fetch_tidy" else Path("fetch_tidy") / rel
        if inside.as_posix() not in names:
            missing.append(inside.as_posix())
    assert sources and not missing, f"the wheel lacks {missing}"
    weights = sorted(p.name for p in (ROOT / "fetch_tidy" / "imagine" / "weights").glob("*.pt"))
    assert weights and all(f"fetch_tidy/imagine/weights/{w}" in names for w in weights)
    for sub in ("meshes", "textures"):
        shipped = sorted((ROOT / "assets" / "ycb" / sub).iterdir())
        assert len(shipped) == 10 and all(f"fetch_tidy/assets/ycb/{sub}/{p.name}" in names for p in shipped)
    assert "fetch_tidy/assets/ycb/objects.json" in names and "fetch_tidy/assets/ycb/README.md" in names


def test_wheel_installs_and_imagines_without_the_source_tree(wheel: Path, tmp_path: Path) -> None:
    target = tmp_path / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "--no-index", "-q", "--target", str(target), str(wheel)],
        check=True,
        capture_output=True,
    )
    env_dir = tmp_path / "venv"
    venv.EnvBuilder(with_pip=False).create(env_dir)
    python = env_dir / "bin" / "python"
    site = subprocess.run(
        [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.strip()
    # The wheel's files first, then this environment's dependencies (a path, not a site dir: its
    # .pth files, among them an editable install's finder, are not read).
    deps = sysconfig.get_paths()["purelib"]
    Path(site, "fetch_tidy_test.pth").write_text(f"{target}\n{deps}\n")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "FETCH_TIDY_YCB_DIR")}
    env["MUJOCO_GL"] = "egl"
    run = subprocess.run(
        [str(python), "-c", PROBE, str(target), str(tmp_path / "cache")],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    words = run.stdout.split()
    assert int(words[words.index("modules") + 1]) > 60
    assert int(words[words.index("imagined") + 1]) >= 1
