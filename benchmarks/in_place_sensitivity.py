"""How much the ``in_place`` rule's layout moves when where the objects stand is known only to a few millimetres.

Usage::

    python benchmarks/in_place_sensitivity.py --data data/in_place [data/in_place_9-10 ...] [--sigmas 1,2,3,5]

``in_place`` puts each class's line as near as there is room to where its objects stand, the
larger lines first and a line that would meet one placed before it at the nearest free spot of
a 1 cm grid (:func:`fetch_tidy.scene.tidy.place_groups`). That choice jumps when a line's
objects move a little. For each validation scene of each ``--data`` folder (an ``in_place``
dataset) this lays the rule out from the objects' true settled positions and again from
positions with Gaussian noise of each ``--sigmas`` (millimetres, each axis), and counts the
layouts in which some object's goal moves more than the arrangement judge's position tolerance
(objects of one class matched as the judge matches them). An agent that reads where the objects
stand from images cannot reach the rule's layout more often than these rates allow at its
precision, whatever it imagines; the oracle reads the simulator. Writes a RESULTS.md section.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import machine, replace_section, write_json  # noqa: E402

from fetch_tidy.assignment import match_within_classes  # noqa: E402
from fetch_tidy.data.dataset import PairDataset  # noqa: E402
from fetch_tidy.errors import ConfigError, SceneError  # noqa: E402
from fetch_tidy.judge import POSITION_TOL  # noqa: E402
from fetch_tidy.scene.catalog import OBJECT_NAMES  # noqa: E402
from fetch_tidy.scene.table import Table  # noqa: E402
from fetch_tidy.scene.tidy import TidyStyle, tidy_layout  # noqa: E402
from fetch_tidy.stats import Rate  # noqa: E402

OUT = Path(__file__).resolve().parent / "results" / "in_place_sensitivity.json"


def moved(names: list[str], at: np.ndarray, base: np.ndarray, noisy: np.ndarray, table: Table) -> bool:
    """Whether the layout from positions ``noisy`` puts some object more than the judge's tolerance
    from its goal of ``base`` (the layout from the true positions ``at``); no room counts as moved."""
    style = TidyStyle(arrangement="in_place")
    try:
        goals = tidy_layout(names, table, style, at=noisy)
    except SceneError:
        return True
    return max(m.distance for m in match_within_classes(names, goals[:, :2], names, base[:, :2])) > POSITION_TOL


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", nargs="+", required=True, help="in_place dataset folder(s); their val split is read")
    p.add_argument("--sigmas", default="1,2,3,5", help="noise on each axis, millimetres, comma-separated")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    sigmas = [float(s) for s in args.sigmas.split(",")]
    rng = np.random.default_rng(args.seed)
    table = Table()
    rows, record = [], {}
    for root in args.data:
        ds = PairDataset(root, "val")
        if ds.tidy_style != "in_place":
            raise ConfigError(f"{root}: a {ds.tidy_style} dataset; this measures in_place")
        scenes = []
        for i in ds.pairs:
            pair = ds.pair(i)
            keep = pair["classes"] >= 0
            names = [OBJECT_NAMES[int(c)] for c in pair["classes"][keep]]
            at = np.asarray(pair["poses"][0][keep][:, :2], dtype=np.float64)
            scenes.append((names, at, tidy_layout(names, table, TidyStyle(arrangement="in_place"), at=at)))
        counts = {}
        for sigma in sigmas:
            n = sum(moved(nm, at, base, at + rng.normal(0, sigma / 1000, at.shape), table) for nm, at, base in scenes)
            counts[sigma] = Rate(int(n), len(scenes))
        name = Path(root).name
        record[name] = {f"{s:g} mm": r.as_dict() for s, r in counts.items()}
        rows.append(f"| {name} ({len(scenes)} scenes) | " + " | ".join(counts[s].format(1) for s in sigmas) + " |")
    command = "python " + " ".join(sys.argv)
    info = machine()
    write_json(OUT, {"command": command, "machine": info, "moved": record})
    body = "\n".join(
        [
            "## The in_place rule under a few millimetres of perception",
            "",
            f"Command: `{command}`  ",
            f"Versions: mujoco {info['packages'].get('mujoco')}, torch {info['packages'].get('torch')}, "
            f"ompl {info['packages'].get('ompl')}, mink {info['packages'].get('mink')}.",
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
        ]
    )
    replace_section(Path(__file__).resolve().parent / "RESULTS.md", "in_place_sensitivity", body)
    print(body)


if __name__ == "__main__":
    main()
