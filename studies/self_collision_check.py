"""How the Fetch's primitive self-collision shapes compare with the link hulls they stand in for.

Usage: ``python -m studies.self_collision_check [--configs 20000] [--seed 0]``.

In simulation the links collide with each other through primitives fitted inside their hulls
(:mod:`fetch_tidy.scene.self_collision`); the planner still checks the hulls. This samples arm,
torso, head and finger configurations (half uniform within the joint limits, half near the
tuck), and for every link pair MuJoCo would collide it measures both distances: hull to hull
(negative: overlap) and shape to shape. It reports

* of the configurations where two hulls overlap by more than the planner's self tolerance (a
  self-collision as the planner judges it), the share where the shapes touch as well, and how
  deep the hulls overlap where they do not;
* that shapes never touch while the hulls are apart by more than twice the fit tolerance;
* the fitted shapes: the share of each hull's volume they fill;
* a picture of the tucked robot, drawn and as its shapes (``--picture``, a PNG).

No timing: the numbers depend only on the Fetch meshes and the fitted table. Written into
RESULTS.md ("self-collision").
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from tqdm import tqdm

from benchmarks.common import OUTPUT, STUDIES_MD, replace_section
from fetch_tidy import atomic
from fetch_tidy import constants as C
from fetch_tidy.motion.collision import SELF_TOLERANCE
from fetch_tidy.scene.builder import HOME_QPOS
from fetch_tidy.scene.fetch_robot import fetch_spec
from fetch_tidy.scene.self_collision import (
    FIT_TOLERANCE,
    GROUP,
    SHAPES,
    is_self_shape,
    link_hull_points,
)

#: Farthest distance measured (metres); pairs farther apart count as this far.
REACH = 0.05


def colliding_pairs(m: mujoco.MjModel) -> list[tuple[int, int]]:
    """Robot body pairs MuJoCo collides: not welded together, not parent and child, not excluded."""
    excluded = {(int(s) >> 16, int(s) & 0xFFFF) for s in m.exclude_signature}
    bodies = sorted({int(m.geom_bodyid[g]) for g in range(m.ngeom) if m.geom_contype[g] or m.geom_conaffinity[g]})
    bodies = [b for b in bodies if m.body(b).name.startswith(C.PREFIX)]
    out = []
    for i, a in enumerate(bodies):
        for b in bodies[i + 1 :]:
            wa, wb = m.body_weldid[a], m.body_weldid[b]
            # MuJoCo's parent filter: one body's weld parent is the other's (the world excepted).
            pa, pb = m.body_weldid[m.body_parentid[wa]], m.body_weldid[m.body_parentid[wb]]
            if wa == wb or (wb and pa == wb) or (wa and pb == wa):
                continue
            if (min(a, b), max(a, b)) in excluded:
                continue
            out.append((a, b))
    return out


def geoms_of(m: mujoco.MjModel, body: int, is_shape: np.ndarray, shapes: bool) -> list[int]:
    """A body's geoms that stand for it: its self shape (or a finger's box), or its hull geoms."""
    colliding = [g for g in range(m.ngeom) if m.geom_bodyid[g] == body and (m.geom_contype[g] or m.geom_conaffinity[g])]
    boxes = [g for g in colliding if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX]
    if shapes:
        return [g for g in colliding if is_shape[g]] or boxes
    return [g for g in colliding if not is_shape[g]]


def distance(m: mujoco.MjModel, d: mujoco.MjData, ga: list[int], gb: list[int]) -> float:
    """Smallest signed distance between two sets of geoms (at most :data:`REACH`)."""
    best = REACH
    for a in ga:
        for b in gb:
            if np.linalg.norm(d.geom_xpos[a] - d.geom_xpos[b]) > m.geom_rbound[a] + m.geom_rbound[b] + REACH:
                continue
            best = min(best, mujoco.mj_geomDistance(m, d, a, b, REACH, None))
    return best


def picture(qpos: np.ndarray, path: Path) -> None:
    """The robot at ``qpos`` from two sides, as drawn (top) and as its self shapes (bottom), as a PNG."""
    spec = fetch_spec()
    for pos, aim in (((1.0, -1.0, 2.5), (-0.4, 0.4, -1.0)), ((-1.0, 1.0, 2.5), (0.4, -0.4, -1.0))):
        spec.worldbody.add_light(pos=list(pos), dir=list(aim))
    m = spec.compile()
    d = mujoco.MjData(m)
    d.qpos[:] = qpos
    mujoco.mj_forward(m, d)
    rows = []
    with mujoco.Renderer(m, 400, 400) as r:
        for drawn in (True, False):
            opt = mujoco.MjvOption()
            opt.geomgroup[GROUP] = 1
            opt.geomgroup[0] = int(drawn)
            tiles = []
            for azimuth in (90.0, 150.0):
                cam = mujoco.MjvCamera()
                cam.lookat[:], cam.distance, cam.azimuth, cam.elevation = (0.0, 0.0, 0.6), 1.9, azimuth, -15.0
                r.update_scene(d, cam, opt)
                tiles.append(r.render())
            rows.append(np.concatenate(tiles, axis=1))
    atomic.write_image(path, np.concatenate(rows, axis=0))


def _distances(m: Any, configs: int, seed: int) -> tuple[Any, Any, int, Any]:
    """Hull and shape distances of every colliding link pair over ``configs`` arm configurations
    (half uniform in the joint limits, half near the tuck); with the pair count and the home pose."""
    d = mujoco.MjData(m)
    pairs = colliding_pairs(m)
    is_shape = is_self_shape(m)
    hull = {b: geoms_of(m, b, is_shape, shapes=False) for pair in pairs for b in pair}
    shape = {b: geoms_of(m, b, is_shape, shapes=True) for pair in pairs for b in pair}
    joints = [j for j in range(m.njnt) if m.joint(j).name.startswith(C.PREFIX) and m.jnt_limited[j]]
    home = d.qpos.copy()
    for name, q in HOME_QPOS.items():
        home[m.jnt_qposadr[m.joint(name).id]] = q
    rng = np.random.default_rng(seed)
    dh, ds = [], []
    for k in tqdm(range(configs), desc="configurations", unit="cfg"):
        d.qpos[:] = home
        for j in joints:
            lo, hi = m.jnt_range[j]
            a = m.jnt_qposadr[j]
            q = rng.uniform(lo, hi) if k % 2 else home[a] + rng.normal(0.0, 0.15 * (hi - lo))
            d.qpos[a] = np.clip(q, lo, hi)
        mujoco.mj_kinematics(m, d)
        for a, b in pairs:
            dh.append(distance(m, d, hull[a], hull[b]))
            ds.append(distance(m, d, shape[a], shape[b]))
    return np.array(dh), np.array(ds), len(pairs), home


def _distance_rows(h: Any, s: Any, n_pairs: int, configs: int) -> list[str]:
    overlap = h < -SELF_TOLERANCE
    caught = overlap & (s < 0)
    missed = overlap & ~(s < 0)
    touching = s < 0
    return [
        "## Self-collision shapes against the link hulls (`studies/self_collision_check.py`)",
        "",
        f"Command: `python -m studies.self_collision_check{''.join(' ' + a for a in sys.argv[1:])}`  ",
        f"{configs} configurations (half uniform in the joint limits, half near the tuck), {n_pairs} link "
        f"pairs each: {len(h)} pair distances. Fit tolerance {1000 * FIT_TOLERANCE:.0f} mm, the planner's self "
        f"tolerance {1000 * SELF_TOLERANCE:.0f} mm.",
        "",
        "| measure | value |",
        "|---|---|",
        f"| hull overlaps deeper than the self tolerance | {int(overlap.sum())} |",
        f"| ... where the shapes touch too | {int(caught.sum())} "
        f"({100 * caught.sum() / max(1, overlap.sum()):.1f} %) |",
        "| deepest hull overlap where the shapes do not touch | "
        + (f"{-1000 * h[missed].min():.1f} mm |" if missed.any() else "none |"),
        "| median hull overlap where the shapes do not touch | "
        + (f"{-1000 * np.median(h[missed]):.1f} mm |" if missed.any() else "none |"),
        f"| pair distances where the shapes touch | {int(touching.sum())} |",
        "| largest hull gap where the shapes touch (should be <= 2x the fit tolerance) | "
        + (f"{1000 * h[touching].max():.1f} mm |" if touching.any() else "none |"),
    ]


def _shape_rows(m: Any) -> list[str]:
    """How much of each link's hull its self-collision shape fills."""
    from scipy.spatial import ConvexHull

    lines = ["| link | shape | hull volume filled |", "|---|---|---|"]
    for sh in SHAPES:
        pts = link_hull_points(m, m.body(sh.body).id)
        assert pts is not None
        r, half, third = sh.size
        if sh.kind == "box":
            vol, what = 8 * r * half * third, f"box {200 * r:.1f} x {200 * half:.1f} x {200 * third:.1f} cm"
        else:
            vol = np.pi * r**2 * 2 * half + (4.0 / 3.0 * np.pi * r**3 if sh.kind == "capsule" else 0.0)
            what = f"{sh.kind} r {100 * r:.1f} cm, {200 * half:.1f} cm long"
        lines.append(f"| {sh.body.removeprefix(C.PREFIX)} | {what} | {100 * vol / ConvexHull(pts).volume:.0f} % |")
    return lines


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--configs", type=int, default=20000)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--picture", type=Path, default=OUTPUT / "self_shapes.png")
    args = p.parse_args()
    m = fetch_spec().compile()
    h, s, n_pairs, home = _distances(m, args.configs, args.seed)
    lines = [*_distance_rows(h, s, n_pairs, args.configs), "", *_shape_rows(m)]
    picture(home, args.picture)
    lines += ["", f"Picture: `{args.picture.name}` in `benchmarks/results/` (top: as drawn; bottom: the shapes)."]
    body = "\n".join(lines)
    replace_section(STUDIES_MD, "self-collision", body)
    print(body)


if __name__ == "__main__":
    main()
