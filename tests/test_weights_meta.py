"""Weights files describe themselves: the styles and classes they learned; a mismatch is a clear error."""

from __future__ import annotations

import pytest
import torch

from fetch_tidy.errors import ConfigError, WeightsError
from fetch_tidy.imagine.arranging import ArrangingImaginer
from fetch_tidy.imagine.networks.arranger import Arranger
from fetch_tidy.imagine.networks.translator import Translator
from fetch_tidy.imagine.translating import TranslatingImaginer
from fetch_tidy.imagine.weights import LEGACY_STYLE_NAMES, SHIPPED, load_weights
from fetch_tidy.scene.catalog import OBJECT_NAMES
from fetch_tidy.scene.tidy import ARRANGEMENTS


def test_shipped_styled_networks_know_the_styles_they_learned(tmp_path):
    net, _ = load_weights(SHIPPED / "arrange.pt", "arranger")
    assert net.style_names == ARRANGEMENTS  # a style input for every style the env knows
    ours, pix2pix = ArrangingImaginer("ours"), TranslatingImaginer("pix2pix")
    assert ours.styles == ("rows", "columns", "size", "in_place")  # asked only for the styles its data held
    no_latent = ArrangingImaginer("no_latent", arrangement="arrange_no_latent.pt")
    assert pix2pix.styles == ("rows", "columns") and no_latent.styles == ("rows", "columns", "size")
    assert ours.can_imagine("in_place") and not pix2pix.can_imagine("size")
    with pytest.raises(ConfigError, match="learned rows, columns;"):
        TranslatingImaginer("pix2pix", style="size")
    # A file from before the env knew in_place names no styles: it has the three of then.
    payload = torch.load(SHIPPED / "pix2pix.pt", weights_only=True)
    payload["kwargs"].pop("style_names")
    old = Translator(style_names=LEGACY_STYLE_NAMES, **payload["kwargs"])
    payload["state_dict"] = old.state_dict()
    torch.save(payload, tmp_path / "pix2pix.pt")
    assert load_weights(tmp_path / "pix2pix.pt", "translator")[0].style_names == LEGACY_STYLE_NAMES


def test_a_network_is_asked_only_for_its_own_styles(tmp_path):
    """A network that learned two styles keeps its input size whatever styles the env gains later."""
    net = Arranger(ngf=8, style_names=("rows", "columns"))
    assert net.in_channels == Arranger(ngf=8).in_channels - (len(ARRANGEMENTS) - 2)
    payload = torch.load(SHIPPED / "arrange.pt", weights_only=True)
    learned = list(load_weights(SHIPPED / "arrange.pt", "arranger")[0].style_names)
    payload["kwargs"]["style_names"] = [*learned, "spiral"]  # one more than it learned
    torch.save(payload, tmp_path / "arrange.pt")
    with pytest.raises(ConfigError, match="does not fit its arranger network"):
        load_weights(tmp_path / "arrange.pt", "arranger")


def test_classes_other_than_the_catalogues_are_refused(tmp_path):
    payload = torch.load(SHIPPED / "segment.pt", weights_only=True)
    payload["classes"] = list(OBJECT_NAMES[:5])
    torch.save(payload, tmp_path / "segment.pt")
    with pytest.raises(WeightsError, match="trained on the object classes"):
        load_weights(tmp_path / "segment.pt", "segmenter")
