"""Drawing placed objects apart: the arranger's own places split a blob its generator drew for several.

The arranger decides where every object goes (its places), then a convolutional generator draws
the tidy mask around them. At 128x96 two objects of one class in a line are a pixel or two apart,
and the generator, which sees its input at an eighth of that resolution in its middle, may draw
them as one bar (tall boxes in a front-to-back line, whose sides the top camera sees, most of
all). pix2pixHD gives its generator instance boundaries for this; the arranger has places. So a
blob of one class that holds several of that class's places is split between them: each pixel
goes to the nearest place (the line halfway between two neighbours), and the pixels where two
places' parts meet become table. No object is added or taken away: a place with no blob stays
undrawn, a blob with no place stays, and a blob with one place is left as it is.
"""

from __future__ import annotations

import numpy as np
import torch
from scipy import ndimage

from fetch_tidy.scene.catalog import SEG_FIRST_OBJECT, SEG_TABLE

#: A place belongs to a blob whose nearest pixel is at most this far (px).
NEAR_PX = 2.0


def split_at_places(mask: torch.Tensor, img: torch.Tensor, cls: torch.Tensor, xy: torch.Tensor) -> torch.Tensor:
    """Class-id masks (B, H, W) with every blob of one class that holds several of its places split
    between them by a line of table pixels. ``img``, ``cls`` (class index, from the first object
    class) and ``xy`` ((T, 2), in the image coordinates of
    :func:`~fetch_tidy.imagine.networks.tokens.coord_planes`, so at any mask size) give each place."""
    b, h, w = mask.shape
    if len(img) == 0:
        return mask
    ids = mask.cpu().numpy()
    px = ((xy[:, 0] + 1) * (w - 1) / 2).detach().cpu().numpy()
    py = ((xy[:, 1] + 1) * (h - 1) / 2).detach().cpu().numpy()
    cut = np.zeros((b, h, w), bool)
    img_np, cls_np = img.cpu().numpy(), cls.cpu().numpy() + SEG_FIRST_OBJECT
    for i in range(b):
        for c in np.unique(cls_np[img_np == i]):
            at = np.flatnonzero((img_np == i) & (cls_np == c))
            if len(at) > 1:
                cut[i] |= _cuts(ids[i] == c, np.stack([px[at], py[at]], 1))
    if not cut.any():
        return mask
    return mask.masked_fill(torch.from_numpy(cut).to(mask.device), SEG_TABLE)


def _cuts(blob_mask: np.ndarray, places: np.ndarray) -> np.ndarray:
    """(H, W) pixels to turn to table so that each blob of ``blob_mask`` holding several of
    ``places`` ((n, 2) x, y px) is one part per place."""
    labels, n = ndimage.label(blob_mask, structure=np.ones((3, 3)))
    cut = np.zeros(blob_mask.shape, bool)
    for blob in range(1, n + 1):
        ys, xs = np.nonzero(labels == blob)
        d2 = (xs[:, None] - places[None, :, 0]) ** 2 + (ys[:, None] - places[None, :, 1]) ** 2
        inside = np.flatnonzero(d2.min(0) <= NEAR_PX**2)
        if len(inside) < 2:
            continue
        owner = np.full(blob_mask.shape, -1)
        owner[ys, xs] = inside[d2[:, inside].argmin(1)]
        right = (owner[:, :-1] >= 0) & (owner[:, 1:] >= 0) & (owner[:, :-1] != owner[:, 1:])
        down = (owner[:-1, :] >= 0) & (owner[1:, :] >= 0) & (owner[:-1, :] != owner[1:, :])
        cut[:, :-1] |= right
        cut[:-1, :] |= down
    return cut
