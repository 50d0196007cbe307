"""A user's mistake or a full disk gets a one-line answer from the CLI, never a traceback."""

from __future__ import annotations

import errno
import os
import subprocess
import sys
from pathlib import Path

import pytest

from fetch_tidy.cli import main


def _run(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "MUJOCO_GL": "egl"}
    return subprocess.run(
        [sys.executable, "-m", "fetch_tidy.cli", *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=300
    )


@pytest.fixture
def blocked(tmp_path: Path) -> Path:
    """A regular file where a folder would have to be: nothing can be written beneath it."""
    f = tmp_path / "not-a-folder"
    f.write_text("x")
    return f


def _cases(tmp_path: Path, blocked: Path, dataset: Path) -> list[tuple[list[str], str]]:
    return [
        (["data", "show", str(dataset), "--view", "bogus", "--out", str(tmp_path / "s.png")], "view 'bogus'"),
        (["benchmark", "--seed", "-1", "--out", str(tmp_path / "b")], "seed '-1'"),
        (["data", "generate", "--out", str(tmp_path / "d"), "--pairs", "1", "--seed", "-3"], "seed '-3'"),
        (["info", "--seed", "-1"], "seed '-1'"),
        (["render", "--out", str(blocked / "e.mp4")], "is a file, not a folder"),
        (["benchmark", "--out", str(blocked / "b")], "is a file, not a folder"),
        (["data", "show", str(dataset), "--out", str(blocked / "s.png")], "is a file, not a folder"),
        (["render", "--out", str(tmp_path / "e.avi")], "unknown file type '.avi'; allowed: .mp4"),
        (["data", "show", str(dataset), "--out", str(tmp_path / "s.gif")], "allowed: .png, .jpg, .jpeg"),
        (["train", "segment", "--data", str(dataset), "--out", str(tmp_path / "r"), "--lr", "nan"], "'nan'"),
        (
            ["train", "segment", "--data", str(dataset), "--out", str(tmp_path / "r"), "--line-order"],
            "--line-order is an option of the arrange, place and pack stages",
        ),
        (
            ["train", "arrange", "--data", str(dataset), "--out", str(tmp_path / "r"), "--fresh-placer"],
            "--fresh-placer keeps the generator of --resume-from",
        ),
        (["assets", "ycb", "--out", str(tmp_path / "y"), "--objects", ""], "no objects given"),
        (["imagine", "--weights", str(tmp_path / "nowhere")], "does not exist"),
    ]


def test_cli_mistakes_exit_2_with_one_line_and_no_traceback(tmp_path, blocked, tiny_pairs):
    failures = []
    for args, words in _cases(tmp_path, blocked, tiny_pairs[0]):
        run = _run(*args, cwd=tmp_path)
        text = run.stderr + run.stdout
        if run.returncode != 2 or "Traceback" in text or words not in text:
            failures.append(f"{args}: exit {run.returncode}: {text[-600:]}")
    assert not failures, "\n".join(failures)


def test_a_full_disk_during_data_generate_is_a_fault_with_a_message(tmp_path, monkeypatch, capsys):
    import fetch_tidy.data.generate as generate

    def full(*_: object, **__: object) -> str:
        raise OSError(errno.ENOSPC, "No space left on device", str(tmp_path / "d" / "shard-00000.npz"))

    monkeypatch.setattr(generate, "write_shard", full)
    args = ["data", "generate", "--out", str(tmp_path / "d"), "--pairs", "2", "--object-set", "proxy"]
    rc = main([*args, "--views", "top", "--size", "32x24", "--objects", "1-2"])
    err = capsys.readouterr().err
    assert rc == 1
    assert "the disk is full" in err and "shard-00000.npz" in err and "Traceback" not in err
