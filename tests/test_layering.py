"""Imports point one way: library < envs < agents < harness; no folder is importable under a second name."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
RULES = {
    # folder: forbidden import prefixes (fetch_tidy/cli/, the top of the stack, is exempt)
    "fetch_tidy": ("fetch_tidy.envs", "fetch_tidy.agents", "fetch_tidy.harness"),
    "envs": ("fetch_tidy.agents", "fetch_tidy.harness"),
    "agents": ("fetch_tidy.harness",),
}


def _imports(path: Path) -> set[str]:
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
    return names


@pytest.mark.parametrize("folder", sorted(RULES))
def test_import_direction(folder):
    bad = []
    for path in sorted((ROOT / folder).rglob("*.py")):
        if path.is_relative_to(ROOT / "fetch_tidy" / "cli"):
            continue
        for name in _imports(path):
            if name.startswith(RULES[folder]):
                bad.append(f"{path.relative_to(ROOT)} imports {name}")
    assert not bad, "\n".join(bad)


#: The training side: what runs at inference never imports it.
TRAINING = ("fetch_tidy.imagine.training", "fetch_tidy.data.generate")
IMAGINE = ROOT / "fetch_tidy" / "imagine"


def test_inference_never_imports_training():
    """Everything in ``imagine`` outside ``imagine/training`` (the imaginers, the networks, the
    weights files, the evaluation) and all of perception run without the training code."""
    inference = [p for p in IMAGINE.rglob("*.py") if not p.is_relative_to(IMAGINE / "training")]
    inference += list((ROOT / "fetch_tidy" / "perception").rglob("*.py"))
    bad = []
    for path in sorted(inference):
        bad += [f"{path.relative_to(ROOT)} imports {m}" for m in _imports(path) if m.startswith(TRAINING)]
    assert not bad, "\n".join(bad)


def test_the_networks_import_only_networks_and_the_library_below():
    """``imagine/networks`` is the bottom of imagination: no imaginer, evaluation or training above it."""
    bad = []
    for path in sorted((IMAGINE / "networks").rglob("*.py")):
        for m in _imports(path):
            if m.startswith("fetch_tidy.imagine.") and not m.startswith("fetch_tidy.imagine.networks"):
                bad.append(f"{path.relative_to(ROOT)} imports {m}")
    assert not bad, "\n".join(bad)


def test_the_torch_code_does_not_import_the_scene_builder():
    bad = [
        f"{path.name} imports {m}"
        for path in sorted((ROOT / "fetch_tidy" / "imagine").rglob("*.py"))
        for m in _imports(path)
        if m == "fetch_tidy.scene.builder"
    ]
    assert not bad, "\n".join(bad)


SKILLS = ROOT / "agents" / "skills"


def test_skills_never_import_the_env_module():
    """The skills act through the robot interface; constants they share live in the library (e.g.
    the IK seed of the ready pose), not in the env module."""
    bad = []
    for path in sorted(SKILLS.glob("*.py")):
        tree = ast.parse(path.read_text())
        for node in tree.body:  # imports under `if TYPE_CHECKING:` are types only
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("fetch_tidy.envs"):
                bad.append(f"{path.name} imports {node.module}")
    assert not bad, "\n".join(bad)


#: Where anything above the env may reach the simulator: the robot's sim implementation, the privileged door.
DOORS = (SKILLS / "robot.py", ROOT / "agents" / "privileged.py")
ABOVE_THE_ENV = (ROOT / "agents", ROOT / "harness", ROOT / "fetch_tidy" / "cli")


def test_nothing_above_the_env_touches_the_simulator_but_the_robot_and_the_door():
    """Agents, skills, the harness and the command line never read ``env.unwrapped``."""
    bad = []
    for folder in ABOVE_THE_ENV:
        for path in sorted(folder.rglob("*.py")):
            if path in DOORS:
                continue
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, ast.Attribute) and node.attr == "unwrapped":
                    bad.append(f"{path.relative_to(ROOT)}:{node.lineno} reads .unwrapped")
    assert not bad, "\n".join(bad)


#: What a skill may read of a MuJoCo model: nothing (the robot's facts come as plain values).
MODEL_FIELDS = ("actuator_", "dof_", "jnt_", "body_", "geom_")


def test_skills_read_no_model_fields():
    bad = []
    for path in sorted(SKILLS.glob("*.py")):
        if path in DOORS:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Attribute) and node.attr.startswith(MODEL_FIELDS):
                bad.append(f"{path.name}:{node.lineno} reads .{node.attr}")
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize("folder", ["agents", "envs", "harness", "assets"])
def test_a_source_folder_cannot_be_imported_under_its_bare_name(folder):
    """From the repository root, ``import agents`` would load a second copy of ``fetch_tidy.agents``
    (its own registries and classes); it fails with a message naming the one import name."""
    proc = subprocess.run(
        [sys.executable, "-c", f"import {folder}"], cwd=ROOT, capture_output=True, text=True, check=False
    )
    assert proc.returncode != 0
    assert f"import it as fetch_tidy.{folder}" in proc.stderr


def test_the_installed_names_are_the_one_copy():
    import fetch_tidy.agents.registry as registry

    assert sys.modules["fetch_tidy.agents.registry"] is registry
    assert not any(name == "agents" or name.startswith("agents.") for name in sys.modules)
