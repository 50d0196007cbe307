"""The failure-path probe: bad inputs to the env and the CLI, and faults injected into the files a run
reads and writes. Every input must get a clear error (one of fetch-tidy's own, naming the input)
or be a documented acceptance; every fault must be survived with nothing lost.

Run ``python -m benchmarks.failure_paths`` (writes ``OUT/failure_paths.json`` and the
"failure-paths" section of ``benchmarks/RESULTS.md``); ``tests/test_failure_probe.py`` runs it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any


@dataclass
class Case:
    """One probe case: ``run()`` does the input or fault; ``judge(outcome)`` says whether what happened
    is a clear error or a clean recovery (an outcome is the exception raised, or the value returned)."""

    group: str
    name: str
    run: Callable[[], Any]
    judge: Callable[[Any], bool]


@dataclass
class Verdict:
    """What a case did: passed, and a line saying what happened."""

    group: str
    name: str
    passed: bool
    what: str


def play(case: Case) -> Verdict:
    """Run one case; an exception is its outcome (a crash the judge does not accept fails it)."""
    try:
        outcome: Any = case.run()
    except BaseException as exc:  # noqa: BLE001 - the probe judges whatever was raised
        if isinstance(exc, KeyboardInterrupt):
            raise
        outcome = exc
    try:
        passed = bool(case.judge(outcome))
    except Exception as exc:  # noqa: BLE001 - a judge that cannot read the outcome fails the case
        passed, outcome = False, exc
    what = f"{type(outcome).__name__}: {outcome}" if isinstance(outcome, BaseException) else f"returned {outcome!r}"
    return Verdict(case.group, case.name, passed, what[:300])
