"""Imports point one way: library modules never import envs or agents, envs never imports agents."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
RULES = {
    # folder: forbidden import prefixes (fetch_tidy/cli/, the top of the stack, is exempt)
    "fetch_tidy": ("fetch_tidy.envs", "fetch_tidy.agents"),
    "envs": ("fetch_tidy.agents",),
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


#: Where an agent may reach the simulator: the robot interface's sim implementation, the oracle's door.
DOORS = (SKILLS / "robot.py", ROOT / "agents" / "privileged.py")


def test_agents_touch_the_simulator_only_through_the_robot_and_the_oracle_door():
    """Agents and skills never read ``env.unwrapped``; the harness (it judges) is exempt."""
    bad = []
    for path in sorted((ROOT / "agents").rglob("*.py")):
        if path in DOORS or path.is_relative_to(ROOT / "agents" / "harness"):
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Attribute) and node.attr == "unwrapped":
                bad.append(f"{path.relative_to(ROOT)}:{node.lineno} reads .unwrapped")
    assert not bad, "\n".join(bad)


def test_the_harness_is_imported_by_no_agent_or_skill():
    bad = []
    for path in sorted((ROOT / "agents").rglob("*.py")):
        if path.is_relative_to(ROOT / "agents" / "harness"):
            continue
        bad += [
            f"{path.relative_to(ROOT)} imports {m}" for m in _imports(path) if m.startswith("fetch_tidy.agents.harness")
        ]
    assert not bad, "\n".join(bad)
