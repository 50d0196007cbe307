"""The learned arrangement taken apart: the placer and the generator, each measured alone.

Usage: ``python -m studies.arrange_stages --data data/rows data/columns [--split val] [--train-data DIR ...]``.

On the true messy masks of a split (the segmentation left out), for each shipped arranger:

* **placer error**: distance (px) from each object's place, as the arranger puts it given the
  table's true counts (its line packing for a style it is fitted to, else its placer), to its
  place in the true tidy image (the centroid of its pixels);
* **count consistency with the true places**: share of scenes whose generated tidy mask holds
  exactly the table's objects when the generator gets the true places (the generator alone);
* **count consistency with the placer's places**: the same with the placer's places from the
  true counts (placer and generator, counting left out);
* **count consistency from the counted masks**: the arranger as the imaginer runs it, counting
  the true messy mask itself;
* the same two (placer error, counted count consistency) apart for scenes whose object set (tidy
  style and classes with their counts) occurs in the training split of ``--train-data`` (default
  ``--data``) and scenes whose set does not: the tidy layout is a function of the object set, so
  this tells what the placer remembers from what it works out.

Writes ``benchmarks/results/arrange_stages/results.json`` and the table into RESULTS.md.
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

from benchmarks.common import STUDIES_MD, machine, replace_section, write_json
from fetch_tidy.data.dataset import PairDataset
from fetch_tidy.imagine.counters import COUNTERS, ObjectCounter, make_counter
from fetch_tidy.imagine.networks.arranger import Arranger
from fetch_tidy.imagine.networks.tensors import style_index
from fetch_tidy.imagine.networks.tokens import placement_planes
from fetch_tidy.imagine.training.pair_tokens import pair_objects
from fetch_tidy.imagine.weights import SHIPPED, load_weights
from fetch_tidy.scene.catalog import NUM_SEG_CLASSES, SEG_FIRST_OBJECT


def object_set(style: int, classes: np.ndarray) -> tuple[int, tuple[int, ...]]:
    """What decides a scene's tidy layout: its tidy style and its objects' classes with their counts."""
    return style, tuple(sorted(int(c) for c in classes if c >= 0))


def training_sets(roots: list[str]) -> set[tuple[int, tuple[int, ...]]]:
    """Object sets of the training split of dataset folders."""
    out = set()
    for root in roots:
        ds = PairDataset(root, "train", views=("top",))
        style = style_index(ds.tidy_style)
        for i in ds.pairs:
            out.add(object_set(style, ds.pair(i)["classes"]))
    return out


def measure(
    net: Arranger, roots: list[str], split: str, counter: ObjectCounter, seen_sets: set[tuple[int, tuple[int, ...]]]
) -> dict[str, Any]:
    errors: list[float] = []
    flags: dict[str, list[bool]] = {"true_places": [], "placer": [], "counted": []}
    seen: list[bool] = []
    seen_objects: list[bool] = []
    for root in roots:
        ds = PairDataset(root, split, views=("top",))
        view = ds.views[0]
        style = torch.tensor([style_index(ds.tidy_style, net.style_names)])
        for i in tqdm(ds.pairs, desc=f"{Path(root).name}", leave=False):
            pair = ds.pair(i)
            classes = pair["classes"]
            seen.append(object_set(int(style), classes) in seen_sets)
            want = Counter((classes[classes >= 0] + SEG_FIRST_OBJECT).tolist())
            cls, rank, xy, feats = pair_objects(pair["instance"][:, view], pair["semantic"][0, view], classes)
            where = torch.from_numpy(feats)
            mask = torch.from_numpy(pair["semantic"][0, view].astype(np.int64))[None]
            h, w = mask.shape[1:]
            img = torch.zeros(len(cls), dtype=torch.long)
            cls_t, rank_t = torch.tensor(cls, dtype=torch.long), torch.tensor(rank, dtype=torch.long)
            true_xy = torch.tensor(xy, dtype=torch.float32).reshape(-1, 2)
            counts = torch.bincount(cls_t, minlength=NUM_SEG_CLASSES - SEG_FIRST_OBJECT)[None]
            with torch.no_grad():
                placed = net.places(img, cls_t, rank_t, counts, style, where=where)
                for key, places in (("true_places", true_xy), ("placer", placed)):
                    logits = net.net(net.inputs(mask, style, placement_planes(img, cls_t, places, 1, h, w)))
                    flags[key].append(counter.count(logits.argmax(1)[0].numpy())[0] == want)
                out = net(mask, style, counter.centres(mask.numpy())).argmax(1)[0].numpy()
            flags["counted"].append(counter.count(out)[0] == want)
            scale = torch.tensor([(w - 1) / 2, (h - 1) / 2])
            errors += ((placed - true_xy) * scale).norm(dim=1).tolist()
            seen_objects += [seen[-1]] * len(cls)
    e, e_seen = np.array(errors), np.array(seen_objects)
    s, counted = np.array(seen), np.array(flags["counted"])
    return {
        "scenes": len(flags["counted"]),
        "objects": len(e),
        "placer_error_px_median": float(np.median(e)),
        "placer_error_px_p90": float(np.percentile(e, 90)),
        "placer_error_over_3px": float((e > 3).mean()),
        **{f"count_consistency_{k}": float(np.mean(v)) for k, v in flags.items()},
        "scenes_with_a_seen_object_set": float(s.mean()),
        "placer_error_px_median_seen": float(np.median(e[e_seen])) if e_seen.any() else float("nan"),
        "placer_error_px_median_unseen": float(np.median(e[~e_seen])) if (~e_seen).any() else float("nan"),
        "count_consistency_counted_seen": float(counted[s].mean()) if s.any() else float("nan"),
        "count_consistency_counted_unseen": float(counted[~s].mean()) if (~s).any() else float("nan"),
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", nargs="+", required=True)
    p.add_argument("--split", default="val")
    p.add_argument("--train-data", nargs="+", default=None, help="the arrangers' training data (default --data)")
    p.add_argument("--weights", type=Path, default=SHIPPED)
    p.add_argument("--counter", default="learned", choices=COUNTERS, help="how objects are counted (default learned)")
    p.add_argument("--out", type=Path, default=Path("benchmarks/results/arrange_stages"))
    args = p.parse_args()
    torch.set_grad_enabled(False)
    _, seg_meta = load_weights(args.weights / "segment.pt", "segmenter")
    areas = {int(k): float(v) for k, v in seg_meta["object_area_px"].items()}
    counter = make_counter(args.counter, args.weights, areas)
    seen_sets = training_sets(args.train_data or args.data)
    results: dict[str, Any] = {}
    for method, name in (("ours", "arrange.pt"), ("no_latent", "arrange_no_latent.pt")):
        net, _ = load_weights(args.weights / name, "arranger")
        assert isinstance(net, Arranger)
        results[method] = measure(net, args.data, args.split, counter, seen_sets)
    command = "python " + " ".join(sys.argv)
    write_json(args.out / "results.json", {"command": command, "split": args.split, "summary": results})
    info = machine()
    lines = [
        "## Learned arrangement, stage by stage (true messy masks)",
        "",
        f"Command: `{command}`  ",
        f"Machine: {info['cpu']}, {info['cores']} cores. Split `{args.split}` of {', '.join(args.data)}; the "
        f"segmentation is left out (true messy masks); objects counted by the {counter.name} counter. "
        "Count consistency: the tidy mask holds exactly the "
        "table's objects by class and count. Seen / unseen: scenes whose object set (style, classes and "
        f"counts) occurs / does not occur in the training split of {', '.join(args.train_data or args.data)}.",
        "",
        "| arranger | scenes | placer error, median / 90th pct | objects placed > 3 px off | count consistency: "
        "true places (generator alone) | placer's places, true counts | counted from the mask (as run) | "
        "scenes with a seen set | placer error, seen / unseen | counted, seen / unseen |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for method, r in results.items():
        lines.append(
            f"| {method} | {r['scenes']} | {r['placer_error_px_median']:.2f} / {r['placer_error_px_p90']:.2f} px | "
            f"{100 * r['placer_error_over_3px']:.1f} % | {100 * r['count_consistency_true_places']:.1f} % | "
            f"{100 * r['count_consistency_placer']:.1f} % | {100 * r['count_consistency_counted']:.1f} % | "
            f"{100 * r['scenes_with_a_seen_object_set']:.1f} % | {r['placer_error_px_median_seen']:.2f} / "
            f"{r['placer_error_px_median_unseen']:.2f} px | {100 * r['count_consistency_counted_seen']:.1f} / "
            f"{100 * r['count_consistency_counted_unseen']:.1f} % |"
        )
    body = "\n".join(lines) + "\n"
    replace_section(STUDIES_MD, "arrange-stages", body)
    print(body)


if __name__ == "__main__":
    main()
