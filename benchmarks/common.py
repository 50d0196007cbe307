"""Shared helpers of the benchmark scripts: machine description and result-table writing."""

from __future__ import annotations

import os
import platform
import subprocess
import sys
from pathlib import Path
from typing import Any

from fetch_tidy import atomic
from fetch_tidy.versions import versions

_HERE = Path(__file__).resolve().parent
#: The packages whose versions every result states (its outcomes can depend on them).
KEY_PACKAGES = ("mujoco", "torch", "ompl", "mink")


def key_versions(packages: dict[str, str]) -> str:
    """``"mujoco 4.0.1, torch 2.13.0+cpu, ompl 2.0.1, mink 1.3.0"`` from a recorded ``versions()``."""
    return ", ".join(f"{key} {packages.get(key)}" for key in KEY_PACKAGES)


def mark(ok: bool) -> str:
    """A bar's mark in a results table: met or not."""
    return "✓" if ok else "✗"


def machine() -> dict[str, Any]:
    """CPU, core count, Python and package versions of this run."""
    cpu = platform.processor()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": sys.version.split()[0],
        "mujoco_gl": os.environ.get("MUJOCO_GL", ""),
        "packages": versions(),
    }


def write_json(path: Path, data: dict[str, Any]) -> None:
    """Write ``data`` as indented JSON, creating the folder, atomically."""
    atomic.write_json(path, data, indent=2)


def replace_section(results_md: Path, key: str, body: str) -> None:
    """Replace (or append) the block between ``<!-- key:start -->`` and ``<!-- key:end -->`` in RESULTS.md."""
    start, end = f"<!-- {key}:start -->", f"<!-- {key}:end -->"
    text = results_md.read_text() if results_md.exists() else "# Benchmark results\n"
    block = f"{start}\n{body.rstrip()}\n{end}"
    if start in text and end in text:
        a = text.index(start)
        b = text.index(end) + len(end)
        text = text[:a] + block + text[b:]
    else:
        text = text.rstrip() + "\n\n" + block + "\n"
    atomic.write_text(results_md, text)


def measure_section(title: str, command: str, machine_line: str, rows: list[tuple[str, str, str]]) -> str:
    """A RESULTS.md section: title, command, machine, and a ``measure | value | target`` table."""
    lines = [
        f"## {title}",
        "",
        f"Command: `{command}`  ",
        machine_line,
        "",
        "| measure | value | target |",
        "|---|---|---|",
    ]
    lines += [f"| {label} | {value} | {target} |" for label, value, target in rows]
    return "\n".join(lines)


#: What the benchmark scripts write themselves: a change there is a record of runs, not a change to the code that ran.
WRITTEN = ("benchmarks/RESULTS.md", "benchmarks/TEST_SUITE_LOG.md", "benchmarks/results")


def commit() -> str:
    """The commit that runs, marked when tracked files other than the run records differ from it."""
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=_HERE)
    status = ["git", "status", "--porcelain", "--untracked-files=no", "--", ".", *(f":!{p}" for p in WRITTEN)]
    dirty = subprocess.run(status, capture_output=True, text=True, cwd=_HERE.parent)
    return head.stdout.strip() + (" (with local changes)" if dirty.stdout.strip() else "")
