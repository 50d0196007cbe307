"""The versions of the packages whose releases can change an outcome, recorded with every result."""

from __future__ import annotations

import platform
from importlib import metadata

#: Distributions whose version every results file records (physics, learning, planning, IK, images).
PACKAGES = (
    "fetch-tidy",
    "mujoco",
    "mujoco-core",
    "torch",
    "ompl",
    "mink",
    "daqp",
    "numpy",
    "gymnasium",
    "opencv-python-headless",
)


def versions() -> dict[str, str]:
    """``{distribution: version}`` for :data:`PACKAGES` (``"not installed"`` where absent) and Python."""
    out = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def describe(recorded: dict[str, str]) -> str:
    """One line, e.g. ``"mujoco 4.0.1, torch 2.13.0+cpu, ..."``."""
    return ", ".join(f"{k} {v}" for k, v in recorded.items())
