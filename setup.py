"""Package discovery: every package under the four source folders, found, never listed by hand.

The folders ``envs/``, ``agents/``, ``harness/`` and ``assets/`` install as ``fetch_tidy.envs``,
``fetch_tidy.agents``, ``fetch_tidy.harness`` and ``fetch_tidy.assets``, their one import name (each
refuses to be imported under its folder's bare name); everything else is in ``pyproject.toml``.
"""

from setuptools import find_packages, setup

ROOTS = {
    "fetch_tidy": "fetch_tidy",
    "fetch_tidy.envs": "envs",
    "fetch_tidy.agents": "agents",
    "fetch_tidy.harness": "harness",
    "fetch_tidy.assets": "assets",
}

packages = []
for package, folder in ROOTS.items():
    packages += [package] + [f"{package}.{sub}" for sub in find_packages(folder)]

setup(package_dir=ROOTS, packages=packages)
