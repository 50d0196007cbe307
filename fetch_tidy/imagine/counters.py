"""Counting the objects of semantic masks: the learned instance stage, and connected components as its baseline.

One interface (:class:`ObjectCounter`): ``count(masks) -> [Counter(class id -> objects)]`` for a
batch of masks (B, H, W). The imaginers count their input with it, and the evaluation counts the
imagined (and the true) tidy masks with it, so one counter is measured everywhere it is used.

* ``learned`` (:class:`LearnedCounter`): the instance stage (``instances.pt``,
  :class:`~fetch_tidy.imagine.networks.instances.InstanceNet`), one heatmap peak per object;
* ``components`` (:class:`ComponentCounter`): connected components per class, a blob split by
  the typical area of one object (:func:`fetch_tidy.counting.count_objects`).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Protocol

import numpy as np
import numpy.typing as npt
import torch

from fetch_tidy import checks
from fetch_tidy.assignment import match_within_classes
from fetch_tidy.counting import components, objects_in, split_blob
from fetch_tidy.errors import ConfigError

#: The counters by name.
COUNTERS = ("learned", "components")
#: Weights file of the instance stage.
INSTANCES_FILE = "instances.pt"
#: Heatmap peaks at least this likely are objects: chosen on the val split of the training sets
#: (0.3 and 0.4 counted all 4,800 true masks right; 0.5 missed an object in 3 messy masks, 0.6 in 22).
PEAK_THRESHOLD = 0.4


#: One object in a mask: (class id, x, y) pixels.
Centre = tuple[int, float, float]


class ObjectCounter(Protocol):
    """The objects of each semantic mask of a batch: where each is, and how many per class."""

    name: str

    def centres(self, masks: npt.ArrayLike) -> list[list[tuple[int, float, float]]]: ...

    def count(self, masks: npt.ArrayLike) -> list[Counter[int]]: ...


class _FromCentres:
    """``count`` from ``centres``: one object per centre."""

    def centres(self, masks: npt.ArrayLike) -> list[list[tuple[int, float, float]]]:
        raise NotImplementedError

    def count(self, masks: npt.ArrayLike) -> list[Counter[int]]:
        return [Counter(c for c, _, _ in found) for found in self.centres(masks)]


def _batch(masks: npt.ArrayLike) -> npt.NDArray[np.int64]:
    arr = np.asarray(masks)
    if arr.ndim == 2:
        arr = arr[None]
    if arr.ndim != 3:
        raise ConfigError(f"masks of shape {arr.shape}; need (H, W) or (B, H, W) class ids")
    return arr.astype(np.int64)


class ComponentCounter(_FromCentres):
    """Connected components per class, merged neighbours split by ``areas`` (class id -> px of one
    object): a blob of ``k`` objects has the centres of its ``k`` k-means clusters."""

    name = "components"

    def __init__(self, areas: Mapping[int, float] | None = None) -> None:
        self.areas = dict(areas or {})

    def centres(self, masks: npt.ArrayLike) -> list[list[tuple[int, float, float]]]:
        out = []
        for m in _batch(masks):
            found = []
            for blob in components(m):
                typical = self.areas.get(blob.cls)
                k = objects_in(blob.area, typical) if typical else 1
                parts = split_blob(blob.pixels, k)
                for part in parts + [blob.pixels] * (k - len(parts)):  # too small to split: k at its centre
                    ys, xs = part.nonzero()
                    found.append((blob.cls, float(xs.mean()), float(ys.mean())))
            out.append(found)
        return out


class LearnedCounter(_FromCentres):
    """The instance stage: peaks of its object-centre heatmaps (at least ``threshold``)."""

    name = "learned"

    def __init__(self, path: str | Path, threshold: float = PEAK_THRESHOLD, device: str | torch.device = "cpu") -> None:
        from fetch_tidy.imagine.weights import load_weights

        self.net, self.meta = load_weights(path, "instances", device)
        self.threshold = checks.real("threshold", threshold, 0.0, 1.0)
        self.device = torch.device(device)

    @torch.no_grad()
    def centres(self, masks: npt.ArrayLike) -> list[list[tuple[int, float, float]]]:
        """(class id, x, y) pixels of every object found in each mask."""
        from fetch_tidy.imagine.networks.instances import heatmap_peaks

        arr = _batch(masks)
        h, w = arr.shape[1:]
        if h % 8 or w % 8:
            raise ConfigError(f"masks of {w}x{h} px; the instance stage needs sides that divide by 8")
        logits = self.net(torch.from_numpy(arr).to(self.device))
        return heatmap_peaks(logits, self.threshold)


def held_to(found: Sequence[Centre], known: Sequence[Centre]) -> tuple[list[Centre], Counter[int], Counter[int]]:
    """The objects a counter ``found`` in one mask, held to the objects ``known`` to be there (the
    same form, e.g. the objects a robot read with depth, seen in the image): within each class, each
    known object keeps the found centre nearest it (least summed distance); a found centre no known
    object takes is dropped, and a known object no centre was found for is added where it is seen.
    Returns (the centres, in the order found and then the added ones; per class id, how many were
    dropped; how many added)."""
    matches = match_within_classes(
        [c for c, _, _ in found], [(x, y) for _, x, y in found], [c for c, _, _ in known], [(x, y) for _, x, y in known]
    )
    kept = {m.i for m in matches}
    taken = {m.j for m in matches}
    added = [(int(c), float(x), float(y)) for j, (c, x, y) in enumerate(known) if j not in taken]
    dropped = Counter(c for i, (c, _, _) in enumerate(found) if i not in kept)
    out = [f for i, f in enumerate(found) if i in kept] + added
    return out, dropped, Counter(c for c, _, _ in added)


def make_counter(
    name: str, weights: str | Path | None = None, areas: Mapping[int, float] | None = None
) -> ObjectCounter:
    """The counter ``name`` (:data:`COUNTERS`); ``learned`` reads ``instances.pt`` from ``weights``
    (default: the shipped folder), ``components`` splits blobs by ``areas``."""
    from fetch_tidy.imagine.weights import SHIPPED

    checks.choice("counter", name, COUNTERS)
    if name == "components":
        return ComponentCounter(areas)
    path = Path(weights or SHIPPED) / INSTANCES_FILE
    if not path.exists():
        raise ConfigError(
            f"{path} does not exist: the learned counter is the instance stage's weights (fetch-tidy train "
            "instances, then export); or count with connected components (counter 'components')"
        )
    return LearnedCounter(path)
