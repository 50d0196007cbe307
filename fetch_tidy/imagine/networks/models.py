"""The inference networks of goal imagination by kind, each taking and giving what a user has: images
in [0, 1], class-id masks, tidy-style indices. Each is built from a few keyword settings (stored
with its weights) so that a weights file alone rebuilds it; each lives in a module of its own.
"""

from __future__ import annotations

from typing import Any

from torch import nn

from fetch_tidy import checks
from fetch_tidy.plugins import Registry

#: Inference network class of each kind of weights file: the built-ins, then plugins (entry-point
#: group ``fetch_tidy.networks``; a weights file names its kind, so a new network never touches this file).
NETWORKS: Registry[type[nn.Module]] = Registry("network", group="fetch_tidy.networks")
NETWORKS.register("segmenter", "fetch_tidy.imagine.networks.segmenter:Segmenter")
NETWORKS.register("arranger", "fetch_tidy.imagine.networks.arranger:Arranger")
NETWORKS.register("texture", "fetch_tidy.imagine.networks.texture:TextureRestorer")
NETWORKS.register("translator", "fetch_tidy.imagine.networks.translator:Translator")
NETWORKS.register("keypoints", "fetch_tidy.imagine.networks.keypoint_net:KeypointNet")
NETWORKS.register("instances", "fetch_tidy.imagine.networks.instances:InstanceNet")


def build_model(kind: str, kwargs: dict[str, Any]) -> nn.Module:
    """Build an inference network of ``kind`` from its settings."""
    checks.choice("model kind", kind, NETWORKS.names())
    return NETWORKS.get(kind)(**kwargs)
