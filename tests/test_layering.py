"""Imports point one way: library modules never import envs or agents, envs never imports agents."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
RULES = {
    # folder: forbidden import prefixes (fetch_tidy/cli.py, the top of the stack, is exempt)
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
        if path == ROOT / "fetch_tidy" / "cli.py":
            continue
        for name in _imports(path):
            if name.startswith(RULES[folder]):
                bad.append(f"{path.relative_to(ROOT)} imports {name}")
    assert not bad, "\n".join(bad)
