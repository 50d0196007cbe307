"""How much the ``in_place`` rule's layout moves when where the objects stand is known only to a few millimetres.

Usage::

    python -m studies.in_place_sensitivity --data data/in_place [data/in_place_9-10 ...] [--sigmas 1,2,3,5]

``in_place`` puts each class's line as near as there is room to where its objects stand, the
larger lines first and a line that would meet one placed before it at the nearest free spot of
a 1 cm grid (:func:`fetch_tidy.scene.tidy.place_groups`). That choice jumps when a line's
objects move a little. For each validation scene of each ``--data`` folder (an ``in_place``
dataset) this lays the rule out from the objects' true settled positions and again from
positions with Gaussian noise of each ``--sigmas`` (millimetres, each axis), and counts the
layouts in which some object's goal moves more than the arrangement judge's position tolerance
(objects of one class matched as the judge matches them). An agent that reads where the objects
stand from images cannot reach the rule's layout more often than these rates allow at its
precision, whatever it imagines; the oracle reads the simulator. It also counts how many of the
moved layouts the carry judge (:mod:`fetch_tidy.judges.carry`) calls tidy near where the objects stood,
which is what its slack is chosen on. Writes a RESULTS.md section.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.common import OUTPUT, STUDIES_MD, key_versions, machine, replace_section, write_json
from fetch_tidy.assignment import match_within_classes
from fetch_tidy.data.dataset import PairDataset
from fetch_tidy.errors import ConfigError, SceneError
from fetch_tidy.judges.arrangement import POSITION_TOL
from fetch_tidy.judges.carry import CARRY_SLACK, judge_carry
from fetch_tidy.scene.catalog import OBJECT_NAMES
from fetch_tidy.scene.table import Table
from fetch_tidy.scene.tidy import TidyStyle, tidy_layout
from fetch_tidy.stats import Rate

OUT = OUTPUT / "in_place_sensitivity.json"


def outcome(names: list[str], at: np.ndarray, base: np.ndarray, noisy: np.ndarray, table: Table) -> tuple[bool, bool]:
    """Whether the layout from positions ``noisy`` puts some object more than the judge's tolerance
    from its goal of ``base`` (the layout from the true positions ``at``; no room counts as moved),
    and whether the carry judge calls that layout, objects standing on it, tidy near where they stood."""
    style = TidyStyle(arrangement="in_place")
    try:
        goals = tidy_layout(names, table, style, at=noisy)
    except SceneError:
        return True, False
    far = max(m.distance for m in match_within_classes(names, goals[:, :2], names, base[:, :2])) > POSITION_TOL
    return far, judge_carry(names, at, table.standing(goals), base, table).near


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", nargs="+", required=True, help="in_place dataset folder(s); their val split is read")
    p.add_argument("--sigmas", default="1,2,3,5", help="noise on each axis, millimetres, comma-separated")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    sigmas = [float(s) for s in args.sigmas.split(",")]
    rng = np.random.default_rng(args.seed)
    table = Table()
    rows, near_rows, record = [], [], {}
    for root in args.data:
        ds = PairDataset(root, "val")
        if ds.tidy_style != "in_place":
            raise ConfigError(f"{root}: a {ds.tidy_style} dataset; this measures in_place")
        scenes = _scenes(ds, table)
        counts, kept = {}, {}
        for sigma in sigmas:
            got = [outcome(nm, at, base, at + rng.normal(0, sigma / 1000, at.shape), table) for nm, at, base in scenes]
            counts[sigma] = Rate(sum(far for far, _ in got), len(scenes))
            kept[sigma] = Rate(sum(far and near for far, near in got), sum(far for far, _ in got))
        name = Path(root).name
        itself = Rate(sum(judge_carry(nm, at, table.standing(b), b, table).near for nm, at, b in scenes), len(scenes))
        record[name] = {f"{s:g} mm": {"moved": counts[s].as_dict(), "near": kept[s].as_dict()} for s in sigmas}
        record[name]["canonical_near"] = itself.as_dict()
        rows.append(f"| {name} ({len(scenes)} scenes) | " + " | ".join(counts[s].format(1) for s in sigmas) + " |")
        near_rows.append(
            f"| {name} | {itself.successes}/{itself.n} | "
            + " | ".join(f"{kept[s].successes}/{kept[s].n}" for s in sigmas)
            + " |"
        )
    command = "python " + " ".join(sys.argv)
    info = machine()
    write_json(OUT, {"command": command, "machine": info, "moved": record})
    body = _body(command, info, sigmas, rows, near_rows)
    replace_section(STUDIES_MD, "in_place_sensitivity", body)
    print(body)


def _scenes(ds: PairDataset, table: Table) -> list[tuple[list[str], Any, Any]]:
    """(names, messy positions, in_place layout of them) of every pair of ``ds``."""
    scenes = []
    for i in ds.pairs:
        pair = ds.pair(i)
        keep = pair["classes"] >= 0
        names = [OBJECT_NAMES[int(c)] for c in pair["classes"][keep]]
        at = np.asarray(pair["poses"][0][keep][:, :2], dtype=np.float64)
        scenes.append((names, at, tidy_layout(names, table, TidyStyle(arrangement="in_place"), at=at)))
    return scenes


def _body(command: str, info: dict[str, Any], sigmas: list[float], rows: list[str], near_rows: list[str]) -> str:
    return "\n".join(
        [
            "## The in_place rule under a few millimetres of perception",
            "",
            f"Command: `{command}`  ",
            f"Versions: {key_versions(info['packages'])}.",
            "",
            "Share of validation scenes whose `in_place` layout puts some object more than "
            f"{100 * POSITION_TOL:.0f} cm (the judge's tolerance) from where the layout of the true positions "
            "puts it, when the rule is given the objects' positions with Gaussian noise (each axis):",
            "",
            "| set | " + " | ".join(f"sigma {s:g} mm" for s in sigmas) + " |",
            "|---|" + "---|" * len(sigmas),
            *rows,
            "",
            "An agent that reads where objects stand from images reaches the rule's layout no more often "
            "than this allows at its precision; the oracle reads the simulator.",
            "",
            "Of those moved layouts, how many the carry judge (`fetch_tidy.judges.carry`: tidy, each class in one "
            "line, "
            f"carried at most {100 * CARRY_SLACK:.0f} % farther than the layout of the true positions and "
            f"{100 * POSITION_TOL:.0f} cm per object) calls tidy near where the objects stood; its slack is chosen "
            "so that these pass. The first column is the layout of the true positions itself:",
            "",
            "| set | the canonical layout | " + " | ".join(f"moved, sigma {s:g} mm" for s in sigmas) + " |",
            "|---|---|" + "---|" * len(sigmas),
            *near_rows,
        ]
    )


if __name__ == "__main__":
    main()
