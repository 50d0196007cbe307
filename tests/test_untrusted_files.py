"""Files from outside are data: a weights file cannot run code, and weights holding NaN are refused."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest
import torch

from fetch_tidy.errors import WeightsError
from fetch_tidy.imagine.arranging import ArrangingImaginer
from fetch_tidy.imagine.checkpoints import read_checkpoint
from fetch_tidy.imagine.weights import SHIPPED, load_weights


class _Payload:
    """Unpickling this runs ``os.system``: what a malicious ``.pt`` does."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def test_a_pickled_program_in_a_weights_file_is_refused_without_running(tmp_path):
    marker = tmp_path / "ran"
    bad = tmp_path / "weights"
    shutil.copytree(SHIPPED, bad)
    torch.save({"format": "x", "payload": _Payload(marker)}, bad / "segment.pt")
    with pytest.raises(WeightsError, match="never loads"):
        read_checkpoint(bad / "segment.pt")
    with pytest.raises(WeightsError, match="never loads"):
        ArrangingImaginer("ours", weights=bad)
    assert not marker.exists()


@pytest.mark.parametrize("value", [float("nan"), float("inf")])
def test_weights_holding_nan_or_inf_are_refused(tmp_path, value):
    payload = torch.load(SHIPPED / "segment.pt", weights_only=True)
    key = next(k for k, v in payload["state_dict"].items() if v.is_floating_point())
    payload["state_dict"][key] = payload["state_dict"][key].clone().fill_(value)
    torch.save(payload, tmp_path / "segment.pt")
    with pytest.raises(WeightsError, match=f"NaN or infinite values in state_dict.{key}"):
        load_weights(tmp_path / "segment.pt", "segmenter")


def test_every_shipped_weights_file_loads_as_data_only():
    files = sorted(SHIPPED.glob("*.pt"))
    assert len(files) >= 7
    for path in files:
        assert read_checkpoint(path)["format"]


def test_a_damaged_weights_file_names_itself(tmp_path):
    data = (SHIPPED / "segment.pt").read_bytes()
    (tmp_path / "segment.pt").write_bytes(data[: len(data) // 3])
    with pytest.raises(WeightsError, match="segment.pt cannot be read"):
        load_weights(tmp_path / "segment.pt", "segmenter")
