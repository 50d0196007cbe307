"""Object counting on true masks: the learned instance stage against connected components (the baseline).

Usage: ``python -m studies.instance_counting --data DIR [DIR ...] [--weights DIR]``

On the val split of train sets (what choices are made on; a frozen test set's numbers come
from ``fetch-tidy evaluate imagine --final``, its ``ground_truth`` row), for the true messy and
the true tidy mask of every pair: the share of scenes whose count, per class, is exactly the
table's objects, with a 95 % Wilson interval. Each set's object count range is reported apart.
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from pathlib import Path
from typing import Any

from benchmarks.common import STUDIES_MD, machine, replace_section, write_json
from fetch_tidy.data.dataset import PairDataset
from fetch_tidy.imagine.counters import ComponentCounter, make_counter
from fetch_tidy.imagine.weights import SHIPPED, load_weights
from fetch_tidy.scene.catalog import SEG_FIRST_OBJECT
from fetch_tidy.stats import wilson


def measure(root: str, counters: dict[str, Any], batch: int = 64) -> dict[str, Any]:
    ds = PairDataset(root, "val", views=("top",))
    v = ds.views[0]
    hits: dict[str, dict[str, int]] = {f"{c}/{s}": {"ok": 0, "n": 0} for c in counters for s in ("messy", "tidy")}
    for lo in range(0, len(ds.pairs), batch):
        pairs = [ds.pair(i) for i in ds.pairs[lo : lo + batch]]
        want = [Counter((p["classes"][p["classes"] >= 0] + SEG_FIRST_OBJECT).tolist()) for p in pairs]
        for s, scene in enumerate(("messy", "tidy")):
            import numpy as np

            masks = np.stack([p["semantic"][s, v] for p in pairs])
            for name, counter in counters.items():
                got = counter.count(masks)
                h = hits[f"{name}/{scene}"]
                h["ok"] += sum(g == w for g, w in zip(got, want, strict=True))
                h["n"] += len(want)
    env = ds.manifest["env"]
    gap = env.get("tidy_gap", 0.03)
    return {"style": ds.tidy_style, "gap": gap, "objects": f"{env['min_objects']}-{env['max_objects']}", "hits": hits}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", nargs="+", required=True)
    p.add_argument("--weights", type=Path, default=SHIPPED)
    p.add_argument("--out", type=Path, default=Path("benchmarks/results/counting"))
    args = p.parse_args()
    import torch

    torch.set_grad_enabled(False)
    _, seg_meta = load_weights(args.weights / "segment.pt", "segmenter")
    areas = {int(k): float(v) for k, v in seg_meta["object_area_px"].items()}
    counters = {"learned": make_counter("learned", args.weights), "components": ComponentCounter(areas)}
    results = {Path(r).name: measure(r, counters) for r in args.data}
    command = "python " + " ".join(sys.argv)
    write_json(args.out / "results.json", {"command": command, "sets": results})
    info = machine()
    lines = [
        "## Object counting on true masks (val split)",
        "",
        f"Command: `{command}`  ",
        f"Machine: {info['cpu']}, {info['cores']} cores. A scene counts as right when the count, per class, is "
        "exactly the table's objects. Val split (pairs 8 and 9 of every ten) of train sets; 95 % Wilson intervals. "
        + ", ".join(f"{k} {info['packages'].get(k)}" for k in ("mujoco", "torch", "ompl", "mink"))
        + ".",
        "",
        "| set | style | tidy gap (m) | objects | counter | messy masks | tidy masks |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, r in results.items():
        for c in counters:
            cells = []
            for scene in ("messy", "tidy"):
                h = r["hits"][f"{c}/{scene}"]
                lo, hi = wilson(h["ok"], h["n"])
                cells.append(f"{100 * h['ok'] / h['n']:.1f} % ({h['ok']}/{h['n']}; {100 * lo:.1f}-{100 * hi:.1f})")
            lines.append(f"| {name} | {r['style']} | {r['gap']} | {r['objects']} | {c} | {cells[0]} | {cells[1]} |")
    body = "\n".join(lines) + "\n"
    print(body)
    replace_section(STUDIES_MD, "counting", body)


if __name__ == "__main__":
    main()
