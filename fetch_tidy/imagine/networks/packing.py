"""Line packing: where each object goes in a tidy image, for styles that put objects in lines.

A line style is a few numbers: which way the lines run on the table and which way they stack, an
order of the classes along them, the gap between two objects of one class, between two classes
and between two lines, how long a line may be, where the block is centred, and how high on an
object the camera sees its middle. Given those, every object's place follows from the objects'
known sizes (the object catalogue): lines are filled in order, a class kept together in a line
when it fits, a new line started where the next object does not fit; each line is centred and
the block of lines too; the table point goes to the image through the calibrated top camera.

A style may also be *anchored* (:func:`anchored_lines`): each class is its own line, standing as
near as there is room to where that class's objects stand now in the messy image, its objects
in the order they stand along it, and the lines of different classes ``group gap`` apart
(:func:`~fetch_tidy.scene.tidy.place_groups` resolves where two would meet). Its layout then
depends on where the objects are, and it reads them from the messy image (the objects' centres
found there, seen back onto the table through the same camera).

Unlike a network's places, these extrapolate in count by construction: ten objects are packed as
four are. The numbers, and whether a style is anchored, are learned from example pairs of a style
(:func:`~fetch_tidy.imagine.training.fit_packing.fit_style`); a style neither form explains is left
to the arranger's :class:`~fetch_tidy.imagine.networks.placer.Placer`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
import torch
from torch import nn

from fetch_tidy.errors import ConfigError
from fetch_tidy.scene.catalog import NUM_SEG_CLASSES, OBJECT_NAMES, SEG_FIRST_OBJECT, object_info
from fetch_tidy.scene.table import Table
from fetch_tidy.scene.tidy import Group, oriented_extents, place_groups

N_OBJ = NUM_SEG_CLASSES - SEG_FIRST_OBJECT
#: Each class's length along a line and depth across it, and its height (metres, the catalogue's).
LENGTH = np.array([oriented_extents(n)[2] for n in OBJECT_NAMES[:N_OBJ]])
DEPTH = np.array([oriented_extents(n)[1] for n in OBJECT_NAMES[:N_OBJ]])
HEIGHT = np.array([object_info(n).height for n in OBJECT_NAMES[:N_OBJ]])
#: The numbers :class:`LinePacking` holds per style (first dimension: the style).
PER_STYLE = (
    "fitted",
    "key",
    "angle",
    "sign",
    "spacing",
    "centre",
    "lift",
    "width",
    "heading",
    "heading_known",
    "anchored",
    "seen_lift",
)
#: Those a file written before the packing learned headings and anchored lines lacks (loaded as
#: none known, not anchored).
LATER_BUFFERS = ("heading", "heading_known", "anchored", "seen_lift")
#: Coefficients of a token's place in its style's frame: along = c0 + c1 gap + c2 group gap;
#: across = c3 + c4 line gap (metres; :func:`line_coefficients`).
N_COEF = 5


def line_coefficients(
    cls: Sequence[int], rank: Sequence[int], key: npt.ArrayLike, gap: float, group_gap: float, width: float
) -> npt.NDArray[np.float64]:
    """(T, :data:`N_COEF`) coefficients of the places of one scene's objects (class indices ``cls``,
    ranks within their class ``rank``) packed into lines at most ``width`` long, classes in the
    order of ``key`` (lowest first), one class's objects in rank order. Along a line, the first
    object is at the high end; the first line is at the low end across."""
    n = len(cls)
    keys = np.asarray(key, dtype=np.float64)
    order = sorted(range(n), key=lambda k: (keys[cls[k]], cls[k], rank[k]))
    lines: list[list[int]] = [[]]
    used, i = 0.0, 0
    while i < n:
        group = [k for k in order[i:] if cls[k] == cls[order[i]]]
        group_w = LENGTH[cls[group[0]]] * len(group) + gap * (len(group) - 1)
        for k in group:
            w = LENGTH[cls[k]]
            last = lines[-1][-1] if lines[-1] else None
            need = w + ((gap if cls[last] == cls[k] else group_gap) if last is not None else 0.0)
            keeps_group = k == group[0] and used + need - w + group_w > width and group_w <= width
            if last is not None and (used + need > width or keeps_group):
                lines.append([])
                used, need = 0.0, w
            lines[-1].append(k)
            used += need
        i += len(group)
    out = np.zeros((n, N_COEF))
    depths = np.array([DEPTH[[cls[k] for k in line]].max() for line in lines])
    before = np.concatenate([[0.0], np.cumsum(depths)[:-1]])
    for li, line in enumerate(lines):
        same = [cls[a] == cls[b] for a, b in zip(line, line[1:], strict=False)]
        half = sum(LENGTH[cls[k]] for k in line) / 2
        n_same, n_other = sum(same), len(same) - sum(same)
        passed, same_before, other_before = 0.0, 0, 0
        for j, k in enumerate(line):
            out[k] = (
                half - passed - LENGTH[cls[k]] / 2,
                n_same / 2 - same_before,
                n_other / 2 - other_before,
                -depths.sum() / 2 + before[li] + depths[li] / 2,
                li - (len(lines) - 1) / 2,
            )
            passed += LENGTH[cls[k]]
            if j < len(same):
                same_before += same[j]
                other_before += 1 - same[j]
    return out


def back_project(
    camera: npt.NDArray[np.float64], size: tuple[int, int], xy: npt.ArrayLike, z: npt.ArrayLike
) -> npt.NDArray[np.float64]:
    """Table (x, y) seen at image places ``xy`` (N, 2; the coordinates of
    :func:`~fetch_tidy.imagine.networks.tokens.coord_planes`) on planes of height ``z`` (N,), through
    ``camera`` (3, 4: world point to pixels of images of ``size``, (width, height))."""
    pts = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    heights = np.broadcast_to(np.asarray(z, dtype=np.float64), (len(pts),))
    px = (pts + 1) * np.array([(size[0] - 1) / 2, (size[1] - 1) / 2])
    out = np.zeros((len(px), 2))
    for k, ((u, v), zk) in enumerate(zip(px, heights, strict=True)):
        a = np.stack([camera[:, 0], camera[:, 1], -np.array([u, v, 1.0])], 1)
        out[k] = np.linalg.solve(a, -(camera[:, 2] * zk + camera[:, 3]))[:2]
    return out


def seen_on_table(
    camera: npt.NDArray[np.float64],
    size: tuple[int, int],
    xy: npt.ArrayLike,
    cls: Sequence[int],
    lift: npt.ArrayLike,
) -> npt.NDArray[np.float64]:
    """Table (x, y) of objects of classes ``cls`` seen at image places ``xy`` (N, 2), each seen at
    ``lift`` (a share of its class's height: one number, or one per class, (N_OBJ,)) above the table
    (:func:`back_project`)."""
    lifts = np.broadcast_to(np.asarray(lift, dtype=np.float64), (N_OBJ,))[list(cls)]
    return back_project(camera, size, xy, Table().height + lifts * HEIGHT[list(cls)])


def line_offsets(coef: npt.NDArray[np.float64], angle: float, gap: float, line_gap: float) -> npt.NDArray[np.float64]:
    """(T, 2) table offsets from its line's centre of objects with line coefficients ``coef`` (T,
    :data:`N_COEF`) in a line running at ``angle``, ``gap`` between its objects and ``line_gap``
    between stacked lines (one class's: no group gap within)."""
    along = np.array([np.cos(angle), np.sin(angle)])
    across = np.array([-np.sin(angle), np.cos(angle)])
    return np.outer(coef[:, 0] + coef[:, 1] * gap, along) + np.outer(coef[:, 3] + coef[:, 4] * line_gap, across)


def anchored_coefficients(
    cls: Sequence[int], here: npt.NDArray[np.float64], shown: npt.ArrayLike, angle: float, gap: float, width: float
) -> tuple[npt.NDArray[np.float64], list[list[int]]]:
    """((T, :data:`N_COEF`) coefficients of each object's place in its class's line, the tokens of
    each line's class) of one scene's objects (class indices ``cls``) in anchored lines running at
    ``angle``: a class's objects in the order they stand along it (``here``, (T, 2) table x, y now;
    those not ``shown`` in the messy image last), the first at the line's high end; a class longer
    than ``width`` (its objects ``gap`` apart) stacks more lines."""
    along = np.array([np.cos(angle), np.sin(angle)])
    shown = np.asarray(shown, dtype=bool)
    coef = np.zeros((len(cls), N_COEF))
    groups = []
    for c in sorted(set(cls)):
        members = [t for t in range(len(cls)) if cls[t] == c]
        members.sort(key=lambda t: (not shown[t], -float(here[t] @ along) if shown[t] else 0.0))
        ranks = list(range(len(members)))
        coef[members] = line_coefficients([c] * len(members), ranks, np.zeros(N_OBJ), gap, gap, width)
        groups.append(members)
    return coef, groups


def anchored_lines(
    cls: Sequence[int],
    here: npt.NDArray[np.float64],
    shown: npt.ArrayLike,
    angle: float,
    gap: float,
    group_gap: float,
    fallback: npt.ArrayLike,
    table: Table | None = None,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """((T, :data:`N_COEF`) line coefficients, (T, 2) line centres) of one scene's objects laid out
    in anchored lines (:func:`anchored_coefficients`, the lines as long as the table is wide): each
    class one line, ``gap`` between its objects, centred as near as there is room to where its shown
    objects stand (none shown: ``fallback``) and ``group_gap`` from the other lines
    (:func:`~fetch_tidy.scene.tidy.place_groups` on ``table``, default ``Table()``; a class's
    stacked lines are ``group_gap`` apart).

    Raises:
        SceneError: the lines do not fit within reach.
    """
    table = table or Table()
    shown = np.asarray(shown, dtype=bool)
    coef, members_of = anchored_coefficients(cls, here, shown, angle, gap, 2 * table.work_half_width)
    along = np.abs([np.cos(angle), np.sin(angle)])
    across = np.abs([-np.sin(angle), np.cos(angle)])
    offsets = line_offsets(coef, angle, gap, group_gap)
    groups: list[Group] = []
    for members in members_of:
        c = cls[members[0]]
        footprint = along * LENGTH[c] + across * DEPTH[c]
        seen = [t for t in members if shown[t]]
        target = here[seen].mean(0) if seen else np.asarray(fallback, dtype=np.float64)
        groups.append((offsets[members], np.tile(footprint, (len(members), 1)), target))
    labels = [f"anchored line of {len(m)} {OBJECT_NAMES[cls[m[0]]]}" for m in members_of]
    centre = np.zeros((len(cls), 2))
    for members, at in zip(members_of, place_groups(groups, table, group_gap, labels), strict=True):
        centre[members] = at
    return coef, centre


def frame_axes(angle: torch.Tensor, sign: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(..., 2) table directions along the lines and across them (the way they stack)."""
    along = torch.stack([torch.cos(angle), torch.sin(angle)], -1)
    across = sign[..., None] * torch.stack([-torch.sin(angle), torch.cos(angle)], -1)
    return along, across


def project_places(
    coef: torch.Tensor,
    cls: torch.Tensor,
    angle: torch.Tensor,
    sign: torch.Tensor,
    spacing: torch.Tensor,
    centre: torch.Tensor,
    lift: torch.Tensor,
    camera: torch.Tensor,
    size: tuple[int, int],
) -> torch.Tensor:
    """(T, 2) image places (the coordinates of :func:`~fetch_tidy.imagine.networks.tokens.coord_planes`)
    of tokens with line coefficients ``coef`` (T, :data:`N_COEF`) under their style's frame
    (``angle``, ``sign``: (T,)), ``spacing`` (T, 3: gap, group gap, line gap), ``centre`` (T, 2),
    ``lift`` (T,: the share of its height at which an object's middle is seen); ``camera`` (3, 4)
    maps a world point to pixels, for images of ``size`` (width, height)."""
    along, across = frame_axes(angle, sign)
    a = coef[:, 0] + coef[:, 1] * spacing[:, 0] + coef[:, 2] * spacing[:, 1]
    c = coef[:, 3] + coef[:, 4] * spacing[:, 2]
    xy = centre + a[:, None] * along + c[:, None] * across
    z = Table().height + lift * torch.as_tensor(HEIGHT, dtype=xy.dtype)[cls]
    uvw = torch.cat([xy, z[:, None], torch.ones_like(z)[:, None]], 1) @ camera.to(xy.dtype).T
    px = uvw[:, :2] / uvw[:, 2:3]
    w, h = size
    return torch.stack([2 * px[:, 0] / (w - 1) - 1, 2 * px[:, 1] / (h - 1) - 1], 1)


class LinePacking(nn.Module):
    """The learned numbers of each line style (buffers: they are fitted, not trained by gradient
    steps of the arranger) and the places they give. A style not ``fitted`` gives none.

    Beside the places, each style holds the heading its examples give each class (``heading``,
    yaw on the table modulo pi, where ``heading_known``: the examples agree on one), which a
    reader of the imagined mask cannot tell for a nearly square box from a few pixels
    (:meth:`headings`). An ``anchored`` style (:func:`anchored_lines`) also holds each class's
    ``seen_lift``: the share of its height at which the messy image shows an object's middle, by
    which where it stands is seen back onto the table."""

    fitted: torch.Tensor
    key: torch.Tensor
    angle: torch.Tensor
    sign: torch.Tensor
    spacing: torch.Tensor
    centre: torch.Tensor
    lift: torch.Tensor
    width: torch.Tensor
    heading: torch.Tensor
    heading_known: torch.Tensor
    anchored: torch.Tensor
    seen_lift: torch.Tensor
    camera: torch.Tensor
    image_size: torch.Tensor

    def __init__(self, n_styles: int) -> None:
        super().__init__()
        self.register_buffer("fitted", torch.zeros(n_styles, dtype=torch.bool))
        self.register_buffer("key", torch.zeros(n_styles, N_OBJ, dtype=torch.float64))
        self.register_buffer("angle", torch.zeros(n_styles, dtype=torch.float64))
        self.register_buffer("sign", torch.ones(n_styles, dtype=torch.float64))
        self.register_buffer("spacing", torch.zeros(n_styles, 3, dtype=torch.float64))
        self.register_buffer("centre", torch.zeros(n_styles, 2, dtype=torch.float64))
        self.register_buffer("lift", torch.zeros(n_styles, dtype=torch.float64))
        self.register_buffer("width", torch.zeros(n_styles, dtype=torch.float64))
        self.register_buffer("heading", torch.zeros(n_styles, N_OBJ, dtype=torch.float64))
        self.register_buffer("heading_known", torch.zeros(n_styles, N_OBJ, dtype=torch.bool))
        self.register_buffer("anchored", torch.zeros(n_styles, dtype=torch.bool))
        self.register_buffer("seen_lift", torch.zeros(n_styles, N_OBJ, dtype=torch.float64))
        self.register_buffer("camera", torch.zeros(3, 4, dtype=torch.float64))
        self.register_buffer("image_size", torch.zeros(2, dtype=torch.long))

    def set_style(self, s: int, fit: dict[str, npt.ArrayLike]) -> None:
        """Store style ``s``'s fitted numbers (the keys of :func:`~fetch_tidy.imagine.training.fit_packing.fit_style`
        and of :func:`~fetch_tidy.imagine.training.fit_packing.fit_headings`; without the latter, no
        heading is known; without ``anchored``, plain lines)."""
        with torch.no_grad():
            for name in PER_STYLE[1:]:
                buf = getattr(self, name)
                if name in LATER_BUFFERS and name not in fit:
                    buf[s] = 0
                    continue
                buf[s] = torch.as_tensor(np.asarray(fit[name]), dtype=buf.dtype)
            self.fitted[s] = True

    def headings(self, s: int) -> dict[str, float]:
        """Class name -> the heading (yaw, radians, in [0, pi)) style ``s``'s examples give it, for
        the classes they agree on; none for a style not fitted."""
        if not bool(self.fitted[s]):
            return {}
        known = self.heading_known[s].tolist()
        return {OBJECT_NAMES[c]: float(self.heading[s, c]) for c in range(N_OBJ) if known[c]}

    def _load_from_state_dict(self, state_dict: dict[str, torch.Tensor], prefix: str, *args: object) -> None:
        for name in LATER_BUFFERS:  # a file from before headings or anchored lines: none
            state_dict.setdefault(prefix + name, torch.zeros_like(getattr(self, name)))
        super()._load_from_state_dict(state_dict, prefix, *args)

    def forward(
        self,
        img: torch.Tensor,
        cls: torch.Tensor,
        rank: torch.Tensor,
        style: torch.Tensor,
        where: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """((T, 2) places, (T,) whether each has one: its scene's style is fitted) of the tokens
        (image index, class index, rank within class) of scenes of tidy ``style`` (B,); ``where``
        (T, :data:`~fetch_tidy.imagine.networks.tokens.SCENE_FEATURES`): where each token's object
        stands in the messy image (needed by an anchored style)."""
        out = torch.zeros(len(img), 2, dtype=torch.float64)
        has = self.fitted[style[img]] if len(img) else torch.zeros(0, dtype=torch.bool)
        if not bool(has.any()):
            return out.float().to(img.device), has
        st = style[img]
        size = (int(self.image_size[0]), int(self.image_size[1]))
        coef = torch.zeros(len(img), N_COEF, dtype=torch.float64)
        centre, spacing = self.centre[st].clone(), self.spacing[st].clone()
        imgs, clss, ranks = img.tolist(), cls.tolist(), rank.tolist()
        for i in sorted({imgs[t] for t in range(len(imgs)) if has[t]}):
            s = int(style[i])
            ts = [t for t in range(len(imgs)) if imgs[t] == i]
            gap, group_gap, _ = self.spacing[s].tolist()
            if bool(self.anchored[s]):
                if where is None:
                    raise ConfigError(
                        f"style {s} is packed in anchored lines: give the packing where each object stands (where=)"
                    )
                feats = where[ts].detach().cpu().double().numpy()
                of = [clss[t] for t in ts]
                here = seen_on_table(self.camera.numpy(), size, feats[:, :2], of, self.seen_lift[s].numpy())
                found, at = anchored_lines(
                    of, here, feats[:, 5] > 0.5, float(self.angle[s]), gap, group_gap, self.centre[s]
                )
                centre[ts] = torch.from_numpy(at)
                spacing[ts, 2] = group_gap
            else:
                found = line_coefficients(
                    [clss[t] for t in ts],
                    [ranks[t] for t in ts],
                    self.key[s].numpy(),
                    gap,
                    group_gap,
                    float(self.width[s]),
                )
            coef[ts] = torch.from_numpy(found)
        places = project_places(
            coef, cls, self.angle[st], self.sign[st], spacing, centre, self.lift[st], self.camera, size
        )
        out[has] = places[has]
        return out.float().to(img.device), has
