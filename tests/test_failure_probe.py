"""The failure-path probe (``python -m benchmarks.failure_paths``): every bad input gets a clear error
and every injected fault is survived. The env group runs by default; the CLI and fault groups, which
run commands and benchmarks, are slow."""

from __future__ import annotations

import pytest

from benchmarks.failure_paths.__main__ import LEAST, probe


def _check(group: str, tmp_path) -> None:
    verdicts = probe((group,), tmp_path)
    failed = [f"{v.name}: {v.what}" for v in verdicts if not v.passed]
    assert len(verdicts) >= LEAST[group] and not failed, "\n".join(failed)


def test_every_bad_env_input_gets_a_clear_error(tmp_path):
    _check("env", tmp_path)


@pytest.mark.slow
def test_every_bad_cli_input_gets_one_error_line(tmp_path):
    _check("cli", tmp_path)


@pytest.mark.slow
def test_every_injected_fault_is_survived(tmp_path):
    _check("faults", tmp_path)
