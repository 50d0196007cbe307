"""Where the shipped arranger's line packing breaks its lines, against the tidy rule, on random object sets.

Usage::

    python -m studies.line_breaks [--sets 5000] [--seed 1] [--weights DIR]

For each plain-line style the packing learned (rows, columns, size), object sets are drawn as the
scene generator draws them (``sample_classes``: 4-8 objects, then 9-10), and each object's line is
compared between the packing's numbers (:func:`~fetch_tidy.imagine.networks.packing.line_coefficients`
with the fitted gaps and line length) and the rule's layout (``fetch_tidy.scene.tidy``). A set whose
objects are split into lines differently gets a different goal, however well the places are
drawn. The sets are fresh draws, neither a training nor a test split; no image is rendered.
Written to ``benchmarks/results/line_breaks.json`` and a ``RESULTS.md`` section.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from benchmarks.common import OUTPUT, STUDIES_MD, machine, replace_section, write_json
from fetch_tidy.errors import SceneError
from fetch_tidy.imagine.networks.packing import line_coefficients
from fetch_tidy.imagine.weights import SHIPPED, load_weights
from fetch_tidy.scene.catalog import OBJECT_NAMES
from fetch_tidy.scene.messy import sample_classes
from fetch_tidy.scene.table import Table
from fetch_tidy.scene.tidy import TidyStyle, tidy_layout
from fetch_tidy.stats import wilson

OUT = OUTPUT / "line_breaks.json"
#: The generator's default pool (the ten YCB objects less the two it does not draw).
POOL = [n for n in OBJECT_NAMES if n not in ("002_master_chef_can", "035_power_drill")]
COUNTS = ((4, 8), (9, 10))


def lines_of(across: np.ndarray) -> tuple[int, ...]:
    """Each object's line index, from its coordinate across the lines."""
    return tuple(int(i) for i in np.unique(np.round(across, 4), return_inverse=True)[1])


def _count_breaks(packing: Any, style_names: Sequence[str], sets: int, seed: int) -> list[dict[str, Any]]:
    """Per fitted line style and count range: how many of ``sets`` fresh object sets the packing
    splits into lines otherwise than the rule."""
    table = Table()
    rows = []
    for s, style in enumerate(style_names):
        if not bool(packing.fitted[s]) or bool(packing.anchored[s]):
            continue
        key = packing.key[s].numpy()
        gap, group_gap, _ = (float(v) for v in packing.spacing[s])
        width = float(packing.width[s])
        tidy = TidyStyle(arrangement=style)
        # the table axis the lines stack along: lines that run along x (angle 0) stack along y
        axis = 1 if float(torch.cos(packing.angle[s])) ** 2 > 0.5 else 0
        rng = np.random.default_rng(seed)
        for lo, hi in COUNTS:
            wrong = n = 0
            while n < sets:
                try:
                    names = sample_classes(rng, POOL, int(rng.integers(lo, hi + 1)), table, tidy)
                except SceneError:
                    continue
                n += 1
                rule = lines_of(tidy_layout(names, table, tidy)[:, axis])
                cls = [OBJECT_NAMES.index(x) for x in names]
                rank = [cls[:i].count(c) for i, c in enumerate(cls)]
                packed = lines_of(line_coefficients(cls, rank, key, gap, group_gap, width)[:, 4])
                wrong += _partition(packed) != _partition(rule)
            rows.append(
                {
                    "style": style,
                    "objects": f"{lo}-{hi}",
                    "sets": n,
                    "broken_otherwise": wrong,
                    "gap_m": gap,
                    "group_gap_m": group_gap,
                    "line_length_m": width,
                }
            )
    return rows


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sets", type=int, default=5000, help="object sets per style and count range")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--weights", type=Path, default=SHIPPED)
    args = p.parse_args()
    arranger, meta = load_weights(args.weights / "arrange.pt", "arranger")
    packing = arranger.packing
    if packing is None:
        raise SystemExit(f"{args.weights / 'arrange.pt'} has no line packing")
    rows = _count_breaks(packing, arranger.style_names, args.sets, args.seed)
    write_json(
        OUT,
        {
            "command": "python -m studies.line_breaks " + " ".join(sys.argv[1:]),
            "machine": machine(),
            "weights": str(args.weights),
            "rows": rows,
        },
    )
    lines = [
        "## Line breaks of the shipped packing against the rule",
        "",
        f"Command: `python -m studies.line_breaks {' '.join(sys.argv[1:])}`. Object sets drawn as the generator "
        "draws them (fresh, neither a training nor a test split); a set counts when the packing's fitted numbers "
        "split its objects into lines otherwise than the rule.",
        "",
        "| style | objects | sets split otherwise | fitted gap / class gap / line length (m) |",
        "|---|---|---|---|",
    ]
    for r in rows:
        lo, hi = wilson(r["broken_otherwise"], r["sets"])
        lines.append(
            f"| {r['style']} | {r['objects']} | {100 * r['broken_otherwise'] / r['sets']:.2f} % "
            f"({r['broken_otherwise']}/{r['sets']}; 95 % CI {100 * lo:.2f}-{100 * hi:.2f} %) "
            f"| {r['gap_m']:.4f} / {r['group_gap_m']:.4f} / {r['line_length_m']:.4f} |"
        )
    replace_section(STUDIES_MD, "line_breaks", "\n".join(lines))
    print("\n".join(lines))


def _partition(lines: tuple[int, ...]) -> frozenset[frozenset[int]]:
    """Which objects share a line, whatever the lines' order."""
    groups: dict[int, set[int]] = {}
    for k, line in enumerate(lines):
        groups.setdefault(line, set()).add(k)
    return frozenset(frozenset(g) for g in groups.values())


if __name__ == "__main__":
    main()
