"""Pose estimation measured: the geometric estimator on camera images and on goal images.

Usage: ``python -m benchmarks.perception --ycb-dir ../shared/ycb [--scenes 60]``.

On fresh scenes (seeds from 20000, YCB, 4-8 objects, the ``top`` camera):

* **messy scene** (the agent's initial poses), against the true poses: from the depth image's
  top-down map or from the RGB mask alone, with the learned segmentation or the true one;
* **tidy goal images**, against the env's canonical goal: the true tidy scene (its true mask, or
  its segmented RGB) and the goals imagined by each imaginer, read with the table's true counts
  (the repairs of :mod:`fetch_tidy.perception.matching`).

Metrics per object: detection (matched within 3 cm), position error (cm), yaw error (degrees,
modulo a half turn; cans have none) and ADD (cm; mean distance of the model's hull points, ADD-S
for cans). Writes the summary to ``benchmarks/results/perception/results.json`` and the table in RESULTS.md.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from benchmarks.common import RESULTS_MD, machine, replace_section, write_json
from fetch_tidy.assignment import match_within_classes
from fetch_tidy.geometry import quat_yaw
from fetch_tidy.scene.catalog import object_info
from fetch_tidy.versions import versions

DETECTED_M = 0.03


def add_error(points: np.ndarray, est: np.ndarray, true: np.ndarray, symmetric: bool) -> float:
    """ADD (ADD-S when ``symmetric``) between two (x, y, yaw) poses of model ``points`` (N, 3), metres,
    in the table plane (both poses stand on it)."""

    def place(p: np.ndarray) -> np.ndarray:
        c, s = math.cos(p[2]), math.sin(p[2])
        return points[:, :2] @ np.array([[c, s], [-s, c]]) + p[:2]

    b = place(true)
    if symmetric:
        return float(np.linalg.norm(place(est)[:, None] - b[None], axis=-1).min(1).mean())
    # A half turn gives the same footprint (yaw is only known modulo it): the nearer of the two.
    turned = np.array([est[0], est[1], est[2] + math.pi])
    return min(float(np.linalg.norm(place(e) - b, axis=-1).mean()) for e in (est, turned))


def score(names: list[str], est: list[tuple[str, np.ndarray]], truth: np.ndarray, shapes: dict) -> list[dict]:
    """Per true object: matched estimate's errors (None when not detected)."""
    out = []
    for name in sorted(set(names)):
        idx = [i for i, n in enumerate(names) if n == name]
        mine = [p for n, p in est if n == name]
        found = match_within_classes([name] * len(mine), [p[:2] for p in mine], [name] * len(idx), truth[idx, :2])
        matched = {idx[m.j]: mine[m.i] for m in found if m.distance <= DETECTED_M}
        info = object_info(name)
        for i in idx:
            p = matched.get(i)
            if p is None:
                out.append({"name": name, "detected": False})
                continue
            yaw = info.yaw_error(float(p[2]), float(truth[i, 2]))
            out.append(
                {
                    "name": name,
                    "detected": True,
                    "position_cm": float(np.linalg.norm(p[:2] - truth[i, :2]) * 100),
                    "yaw_deg": None if yaw is None else math.degrees(yaw),
                    "add_cm": add_error(shapes[name], p, truth[i], info.symmetric) * 100,
                }
            )
    return out


def summary(rows: list[dict]) -> dict[str, float]:
    det = [r for r in rows if r["detected"]]
    yaw = [r["yaw_deg"] for r in det if r["yaw_deg"] is not None]
    add = [r["add_cm"] for r in det]
    return {
        "objects": len(rows),
        "detection_rate": len(det) / max(1, len(rows)),
        "position_cm_median": float(np.median([r["position_cm"] for r in det])) if det else float("nan"),
        "yaw_deg_median": float(np.median(yaw)) if yaw else float("nan"),
        "add_cm_median": float(np.median(add)) if add else float("nan"),
        "add_under_2cm": float(np.mean([a < 2 for a in add])) if add else 0.0,
    }


def _read_messy(ctx: dict[str, Any], img: dict[str, Any], depth: Any, names: list[str], truth: Any) -> None:
    """Score the table readers (learned or true segmentation, with or without depth) and the
    DOPE-style estimator on the messy table; into ``ctx``'s rows and times."""
    from fetch_tidy.perception.keypoint_estimator import KeypointEstimator
    from fetch_tidy.perception.reader import TableReader

    seg_model, cam, dcam, table, shapes = ctx["seg"], ctx["cam"], ctx["dcam"], ctx["table"], ctx["shapes"]
    rows, times = ctx["rows"], ctx["times"]
    true_seg = img["segmentation"][0].astype(np.uint8)
    for seg_name, segment in (("learned", seg_model.segment_rgb), ("true", lambda _r, s=true_seg: s)):
        for use_depth in (True, False):
            reader = TableReader(segment, cam, table, seg_model.object_area, shapes, dcam if use_depth else None)
            t0 = time.perf_counter()
            _, est = reader.read(img["rgb"], depth if use_depth else None)
            key = f"messy, {seg_name} segmentation, {'depth' if use_depth else 'RGB mask'}"
            times.setdefault(key, []).append(time.perf_counter() - t0)
            rows.setdefault(key, []).extend(score(names, [(e.name, e.pose) for e in est], truth, shapes))
    for planar in (False, True):
        key = f"messy, DOPE-style, RGB, {'EPnP + table plane' if planar else 'EPnP 6-DoF'}"
        ctx["dope"] = KeypointEstimator(ctx["kp_net"], seg_model.segment_rgb, cam, table.height, planar=planar)
        t0 = time.perf_counter()
        est_d = ctx["dope"].estimate(img["rgb"])
        times.setdefault(key, []).append(time.perf_counter() - t0)
        rows.setdefault(key, []).extend(score(names, [(e.name, e.pose) for e in est_d], truth, shapes))


def _read_goals(ctx: dict[str, Any], env: Any, rgb_messy: Any, names: list[str]) -> None:
    """Score the targets read off the true tidy table and off each imagined goal, against the env's
    canonical goal; into ``ctx``'s rows (the env is left arranged at its goal)."""
    from fetch_tidy.perception.matching import goal_targets, targets_from_estimates
    from fetch_tidy.perception.reader import TableReader

    seg_model, cam, table, shapes, rows = ctx["seg"], ctx["cam"], ctx["table"], ctx["shapes"], ctx["rows"]
    w, h = seg_model.size
    counts = dict(Counter(names))
    goals = np.asarray(env.goal_poses)
    env.arrange(env.goal_poses)
    tidy = env.render_images("top", w, h, ("rgb", "segmentation"))
    estimator = TableReader(seg_model.segment_rgb, cam, table, seg_model.object_area, shapes).image
    imagined = {n: im.imagine(rgb_messy) for n, im in ctx["imaginers"].items()}
    goals_rgb = {"tidy, true RGB": (tidy["rgb"], None)}
    goals_rgb.update({f"imagined by {n}": (g.tidy_rgb, g.tidy_mask) for n, g in imagined.items()})
    for key, (rgb_goal, mask_goal) in goals_rgb.items():
        t = targets_from_estimates(ctx["dope"].estimate(rgb_goal, mask_goal), table, counts)
        rows.setdefault(key + ", DOPE-style (EPnP + table plane)", []).extend(
            score(names, list(zip(t.names, t.poses, strict=True)), goals, shapes)
        )
    for key, mask in (
        ("tidy, true mask", tidy["segmentation"][0].astype(np.uint8)),
        ("tidy, segmented RGB", seg_model.segment_rgb(tidy["rgb"])),
        *((f"imagined by {n}", g.tidy_mask) for n, g in imagined.items()),
    ):
        t = goal_targets(mask, estimator, table, counts)
        rows.setdefault(key, []).extend(score(names, list(zip(t.names, t.poses, strict=True)), goals, shapes))
        rows.setdefault(key + ", count-consistent goals only", [])
        if t.count_consistent:
            rows[key + ", count-consistent goals only"].extend(
                score(names, list(zip(t.names, t.poses, strict=True)), goals, shapes)
            )


def _write(args: argparse.Namespace, table_rows: dict[str, dict[str, Any]]) -> None:
    """results.json, and the section of RESULTS.md."""
    args.out.mkdir(parents=True, exist_ok=True)
    write_json(args.out / "results.json", {"scenes": args.scenes, "versions": versions(), "summary": table_rows})
    info = machine()
    lines = [
        "## Pose estimation (geometric and DOPE-style estimators, top camera)",
        "",
        f"Command: `python {' '.join(sys.argv)}`  ",
        f"Machine: {info['cpu']}, {info['cores']} cores. {args.scenes} fresh YCB scenes (seeds 20000+), 4-8 objects. "
        "Messy rows are against the true poses, tidy and imagined rows against the env's canonical goal "
        "(imagined goals read with the table's true counts; the matching repairs what they add or drop). "
        "Detected: matched within 3 cm; the errors are over the detected objects. "
        "Yaw modulo a half turn (cans have none). ADD over the model's hull "
        "points (ADD-S for cans; for the others the nearer of the pose and its half turn). "
        "Summary: `benchmarks/results/perception/results.json`.",
        "",
        "| image | objects | detected | position error, median | yaw error, median | ADD, median | ADD < 2 cm |",
        "|---|---|---|---|---|---|---|",
    ]
    for k, s in table_rows.items():
        lines.append(
            f"| {k} | {s['objects']} | {s['detection_rate']:.1%} | {s['position_cm_median']:.2f} cm "
            f"| {s['yaw_deg_median']:.1f} deg | {s['add_cm_median']:.2f} cm | {s['add_under_2cm']:.0%} |"
        )
    body = "\n".join(lines) + "\n"
    replace_section(RESULTS_MD, "perception", body)
    print(body)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ycb-dir", default=None)
    p.add_argument("--scenes", type=int, default=60)
    p.add_argument("--imaginers", default="rule,ours,no_latent,pix2pix,cyclegan")
    p.add_argument("--out", type=Path, default=Path("benchmarks/results/perception"))
    p.add_argument("--keypoints", type=Path, default=None, help="DOPE-style weights (default: the shipped ones)")
    args = p.parse_args()

    import torch

    from fetch_tidy.envs import FetchTidyEnv
    from fetch_tidy.imagine.imaginers import ImaginerRequest, make_imaginer
    from fetch_tidy.imagine.weights import SHIPPED, load_weights
    from fetch_tidy.perception.camera import Camera
    from fetch_tidy.perception.geometric import model_shapes

    env_kwargs = {"object_set": "ycb", "ycb_dir": args.ycb_dir, "control": "joint", "arm_start": "tucked"}
    env = FetchTidyEnv(**env_kwargs)
    request = ImaginerRequest(env=env_kwargs, size=(128, 96))
    imaginers: dict[str, Any] = {name: make_imaginer(name, request) for name in args.imaginers.split(",")}
    seg_model = imaginers.get("ours") or make_imaginer("pix2pix", request)
    kp_net, _ = load_weights(args.keypoints or SHIPPED / "keypoints.pt", "keypoints", torch.device("cpu"))
    ctx: dict[str, Any] = {"seg": seg_model, "table": env.config.table, "shapes": model_shapes(env.scene)}
    ctx.update(imaginers=imaginers, kp_net=kp_net, rows={}, times={})
    w, h = seg_model.size
    cid = env.scene.camera_ids["top"]
    for k in tqdm(range(args.scenes), desc="perception"):
        env.reset(seed=20000 + k)
        names = list(env.object_names)
        truth = np.array([(q[0], q[1], quat_yaw(q[3:])) for q in env.object_poses()])
        ctx["cam"] = Camera.of(env.model, env.data, cid, w, h)
        ctx["dcam"] = Camera.of(env.model, env.data, cid, 512, 384)
        img = env.render_images("top", w, h, ("rgb", "segmentation"))
        depth = env.render_images("top", 512, 384, ("depth",))["depth"]
        _read_messy(ctx, img, depth, names, truth)
        _read_goals(ctx, env, img["rgb"], names)
    for imaginer in imaginers.values():
        imaginer.close()
    env.close()
    table_rows = {k: summary(v) for k, v in ctx["rows"].items() if v}
    for k, v in ctx["times"].items():
        table_rows[k]["seconds_per_image"] = float(np.median(v))
    _write(args, table_rows)


if __name__ == "__main__":
    main()
